"""A policy zip's size is counted as it is really read (issue 27, row 6): every entry of its
directory, duplicates included, before anything is unpacked; each member read no further
than it declares. Hostile zips are built here, a few KB each, their directories declaring
what real ones would hold (no torch: only the zip is read)."""

import io
import json
import os
import struct
import time
import zipfile
import zlib

import pytest

from xar_pipeline.agents import sb3
from xar_pipeline.agents.sb3 import (
    MAX_FILE_BYTES,
    MAX_UNPACKED_BYTES,
    PolicyZip,
)

#: what SB3's save writes beside the weights, as little of it as parse reads
DATA = json.dumps({"policy_class": {":type:": "<class 'abc.ABCMeta'>"}}).encode()


def packed(members, method=zipfile.ZIP_STORED) -> bytes:
    """A zip of ``members`` (name, bytes), in order; a name may come twice."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", method) as archive:
        for name, content in members:
            archive.writestr(name, content)
    return buffer.getvalue()


def declaring(content: bytes, file_size: int, compress_size: int | None = None,
              crc: int | None = None) -> bytes:
    """``content`` with every entry of its directory declaring ``file_size`` unpacked bytes
    (and ``compress_size`` packed ones, and ``crc``, where given): what a crafted zip says."""
    data = bytearray(content)
    where = data.find(b"PK\x01\x02")
    while where != -1:
        if crc is not None:
            struct.pack_into("<I", data, where + 16, crc)
        if compress_size is not None:
            struct.pack_into("<I", data, where + 20, compress_size)
        struct.pack_into("<I", data, where + 24, file_size)
        where = data.find(b"PK\x01\x02", where + 46)
    return bytes(data)


def refused(content: bytes) -> tuple[str, float]:
    """PolicyZip.parse's refusal of ``content``, one line, and its seconds."""
    started = time.perf_counter()
    with pytest.raises(ValueError) as caught:
        PolicyZip.parse(content)
    message = str(caught.value)
    assert "\n" not in message
    return message, time.perf_counter() - started


def entry(content: bytes, index: int) -> int:
    """Where the ``index``-th entry of the zip's directory starts."""
    where = content.find(b"PK\x01\x02")
    for _ in range(index):
        where = content.find(b"PK\x01\x02", where + 46)
    return where


def test_a_name_given_twice_is_counted_twice_and_refused():
    """16 entries named policy.pth, each declaring 200 MB, in 3.5 MB: a sum over a dict keyed
    by name saw 200 MB, and SB3 unpacked 3.2 GB in 206 s. Every entry is counted now; a
    name may come once."""
    with pytest.warns(UserWarning, match="Duplicate name"):
        zip_ = packed([("data", DATA)] + [("policy.pth", b"w")] * 15)
    message, seconds = refused(declaring(zip_, 200 * 1024**2, 256 * 1024))
    assert message == "it has two members named 'policy.pth'; allowed: each name once"
    assert seconds < 0.5


def test_the_declared_sizes_are_summed_before_anything_is_unpacked():
    members = [("data", DATA)] + [(f"p{i}.pth", b"w") for i in range(5)]
    crafted = declaring(packed(members, zipfile.ZIP_DEFLATED), 200 * 1024**2, 1024**2)
    message, seconds = refused(crafted)
    assert message == (f"it unpacks to {6 * 200 * 1024**2:,} bytes; allowed: at most "
                       f"{MAX_UNPACKED_BYTES:,}")
    assert seconds < 0.5


def test_a_member_that_declares_more_than_its_packed_bytes_hold():
    """Stored, a member's bytes are its size; deflated, at most 1032 times them."""
    message, _ = refused(declaring(packed([("data", DATA)]), 10**6))
    assert message == f"its member 'data' declares 1,000,000 bytes, more than its {len(DATA)} " \
                      "packed bytes hold"
    deflated = packed([("data", DATA)], zipfile.ZIP_DEFLATED)
    message, _ = refused(declaring(deflated, 10**7))
    assert message.startswith("its member 'data' declares 10,000,000 bytes, more than its ")


def test_many_members_are_refused_before_zipfile_lists_them():
    """1.6 million members in 145 MB took zipfile 31 s and 1.08 GB to list: the directory's
    own record is read first (its count, and its size: a record may lie about the count),
    then every entry listed is counted."""
    names = ["data"] + [f"member-{i:04}" for i in range(16)]
    message, _ = refused(packed([(name, b"") for name in names]))
    size = 46 * 17 + sum(map(len, names))  # an entry: 46 bytes and its name
    assert message == f"its directory lists 17 members in {size:,} bytes; allowed: at most " \
                      "16 members in 16,384 bytes"

    def lying(count: int) -> bytes:
        """A zip of ``count`` members whose directory's record says it has 5."""
        many = bytearray(packed([("data", DATA)] + [(f"member-{i:04}", b"")
                                                    for i in range(count - 1)]))
        struct.pack_into("<HH", many, many.rfind(b"PK\x05\x06") + 8, 5, 5)
        return bytes(many)

    message, _ = refused(lying(400))
    assert message == f"its directory lists 5 members in {50 + 399 * 57:,} bytes; allowed: " \
                      "at most 16 members in 16,384 bytes"
    assert refused(lying(100))[0] == "it has 100 members; allowed: at most 16"


def test_only_stored_and_deflated_members():
    """bzip2 unpacks far more than deflate's 1032 to 1, in one read of zipfile's."""
    message, _ = refused(packed([("data", DATA)], zipfile.ZIP_BZIP2))
    assert message == "its member 'data' is packed by method 12; allowed: stored or deflated"


def test_a_member_is_read_no_further_than_it_declares():
    """A deflated member declaring 100 bytes (its CRC theirs) whose stream unpacks to 4 MB:
    the members SB3 is given are the 100 bytes; one whose stream ends short of what it
    declares, or whose bytes are not its CRC's, is refused."""
    zip_ = packed([("data", DATA), ("policy.pth", b"\0" * 4 * 1024**2)], zipfile.ZIP_DEFLATED)
    crafted = bytearray(zip_)
    struct.pack_into("<II", crafted, entry(zip_, 1) + 24 - 8, zlib.crc32(b"\0" * 100),
                     struct.unpack_from("<I", zip_, entry(zip_, 1) + 20)[0])
    struct.pack_into("<I", crafted, entry(zip_, 1) + 24, 100)
    with zipfile.ZipFile(io.BytesIO(PolicyZip.parse(bytes(crafted)).repacked())) as archive:
        assert [(i.filename, i.file_size, i.compress_type) for i in archive.infolist()] == [
            ("data", len(DATA), zipfile.ZIP_STORED), ("policy.pth", 100, zipfile.ZIP_STORED)]
    short = packed([("data", DATA), ("policy.pth", b"0123456789")], zipfile.ZIP_DEFLATED)
    crafted = bytearray(short)
    struct.pack_into("<I", crafted, entry(short, 1) + 24, 1000)
    with pytest.raises(ValueError, match=r"^its member 'policy.pth' holds 10 bytes, not the "
                                         r"1,000 it declares$"):
        PolicyZip.parse(bytes(crafted)).repacked()
    other = packed([("data", DATA), ("policy.pth", b"0123456789")]).replace(b"0123456789",
                                                                            b"9876543210")
    with pytest.raises(ValueError, match=r"^BadZipFile: Bad CRC-32 for file 'policy.pth'$"):
        PolicyZip.parse(other).repacked()
    damaged = packed([("data", DATA)]).replace(DATA, DATA.upper())
    with pytest.raises(ValueError, match=r"^BadZipFile: Bad CRC-32 for file 'data'$"):
        PolicyZip.parse(damaged)  # not "not a zip file": zipfile says what is damaged


@pytest.mark.parametrize("depth, message", [
    (40, "its 'data' entry nests deeper than 32"),
    (100_000, "its 'data' entry nests deeper than 32"),  # json.loads: a RecursionError
])
def test_deep_json_in_data_is_one_line(depth, message):
    text = '{"a": ' + "[" * depth + "]" * depth + "}"
    assert refused(packed([("data", text.encode())]))[0] == message


def test_a_policy_file_that_cannot_be_read_is_one_line(tmp_path, monkeypatch):
    """A path component over 255 characters (ENAMETOOLONG), a folder, a FIFO (never waited
    on) and a 3 GB sparse file (never read whole): PolicyZip.read names what is wrong, the
    caller the file."""
    with pytest.raises(ValueError) as caught:
        PolicyZip.read(tmp_path / ("p" * 300 + ".zip"))
    assert str(caught.value) == "cannot read it (File name too long); allowed: a policy zip"
    with pytest.raises(ValueError, match=r"^a folder; allowed: a policy zip$"):
        PolicyZip.read(tmp_path)
    os.mkfifo(tmp_path / "fifo.zip")
    with pytest.raises(ValueError, match=r"^a FIFO, not a file; allowed: a policy zip$"):
        PolicyZip.read(tmp_path / "fifo.zip")
    big = tmp_path / "big.zip"
    with open(big, "wb") as file:
        file.truncate(3 * 1024**3)
    assert MAX_FILE_BYTES == 512 * 1024**2  # read, not stat()-ed: a smaller bound keeps it fast
    monkeypatch.setattr(sb3, "MAX_FILE_BYTES", 1024**2)
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"^over 1,048,576 bytes; allowed: a policy zip of at "
                                         r"most 1,048,576 bytes$"):
        PolicyZip.read(big)
    assert time.perf_counter() - started < 0.5

from xml.etree import ElementTree

import pytest

from xar_pipeline.envs.keydoor import KeyDoorDynamics, state_label
from xar_pipeline.errors import RunFolderError
from xar_pipeline.types import Transition
from xar_pipeline.world_model import (
    build_world_model,
    enumerate_world_model,
    load_world_model,
    save_world_model,
)
from xar_pipeline.world_model import io

from tests.cli import xar


def assert_same_graph(a, b):
    assert dict(a.nodes(data=True)) == dict(b.nodes(data=True))
    assert sorted(a.edges(keys=True, data=True)) == sorted(b.edges(keys=True, data=True))
    assert a.graph == b.graph


def test_graphml_round_trip_is_lossless(tmp_path, tiny_layout):
    ideal = enumerate_world_model(KeyDoorDynamics(tiny_layout), state_label=state_label)
    learned = build_world_model([
        Transition((1, 2, 3, 0, 0), "pickup", (1, 2, 3, 1, 0), 0.0, False),
        Transition((1, 2, 3, 0, 0), "left", (1, 2, 2, 0, 0), 0.0, False),
        Transition((1, 2, 3, 0, 0), "left", (1, 2, 2, 0, 0), 0.0, False),
        Transition((3, 2, 1, 1, 1), "forward", (3, 3, 1, 1, 1), 0.1234567890123, True),
    ], state_label=state_label)
    for graph in (ideal, learned):
        path = save_world_model(graph, tmp_path / "wm.graphml")
        assert_same_graph(graph, load_world_model(path))


def test_missing_or_corrupt_file_gives_a_clear_error(tmp_path):
    with pytest.raises(RunFolderError, match="no such world model file"):
        load_world_model(tmp_path / "absent.graphml")
    bad = tmp_path / "bad.graphml"
    bad.write_text("<graphml><graph")
    with pytest.raises(RunFolderError, match="not a readable world model"):
        load_world_model(bad)


def test_save_world_models_writes_both_and_summarizes(tmp_path):
    from xar_pipeline.types import Transition
    from xar_pipeline.world_model import build_world_model, load_world_model, save_world_models

    seen = {Transition((0,), "go", (1,), 0.0, False): 3}
    ideal = build_world_model({**seen, Transition((0,), "stay", (0,), 0.0, False): 1},
                              kind="ideal")
    entry = save_world_models(build_world_model(seen), ideal, tmp_path, "room")
    assert entry["learned"] == {"nodes": 2, "edges": 1, "transitions": 3,
                                "path": "world_models/room_learned.graphml"}
    assert entry["ideal"]["edges"] == 2 and entry["edge_coverage"] == 0.5
    assert entry["n_differences"] == 1  # (0,) stay: only the ideal model has it
    assert load_world_model(tmp_path / entry["ideal"]["path"]).number_of_edges() == 2


GRAPHML = ('<graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
           '<key id="d1" for="node" attr.name="label" attr.type="string"/>'
           '<key id="d2" for="edge" attr.name="count" attr.type="long"/>'
           '<graph edgedefault="directed">{}</graph></graphml>')
EDGE = '<node id="1,2"/><node id="1,3"/><edge source="1,2" target="1,3" id="forward"/>'
#: An XML "billion laughs": ten entities, each ten of the one before: 10^10 characters.
LAUGHS = ('<?xml version="1.0"?><!DOCTYPE graphml [<!ENTITY a0 "xxxxxxxxxx">'
          + "".join(f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 10)) + ']>'
          + GRAPHML.format('<node id="1,2"><data key="d1">&a9;</data></node>'))


@pytest.mark.parametrize("text, message", [
    (LAUGHS, "a document type declaration (<!DOCTYPE graphml ...>); allowed: GraphML without one"),
    ('<?xml version="1.0"?><!DOCTYPE g [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
     + GRAPHML.format('<node id="1"><data key="d1">&x;</data></node>'), "<!DOCTYPE g ...>"),
    (GRAPHML.format(f'<node id="{"1" * 5000},1"/>'),
     "(5002 characters): not a state; allowed: integers of up to 9 digits"),
    (GRAPHML.format('<node id="1,2"/><node/>'), "node id 'None' (a node without id"),
    (GRAPHML.format('<node id="1"/><edge target="1" id="left"/>'),
     "node id 'None' (a node without id, or an edge without source or target)"),
    (GRAPHML.format(EDGE.replace(' id="forward"', "")), "edge '1,2' -> '1,3': no id"),
    (GRAPHML.format(EDGE).replace("directed", "undirected"), "an undirected graph"),
    (GRAPHML.format(EDGE.replace('id="forward"/>', f'id="forward"><data key="d2">{"9" * 5000}'
                                 '</data></edge>')),
     "not a readable world model GraphML file (Exceeds the limit (4300 digits)"),
    (GRAPHML.format(EDGE).replace('attr.type="long"', 'attr.type="blob"'), "not a readable"),
    (GRAPHML.format('<node id="1" yfiles.foldertype="group"/>'), "not a readable"),
    (GRAPHML.format('<node id="1" yfiles.foldertype="group"><graph>' * 2000
                    + "</graph></node>" * 2000), "not a readable"),  # networkx recurses
    ("", "not a readable world model GraphML file (no element found: line 1, column 0)"),
    ("<graphml><graph", "not a readable"),
])
def test_hostile_or_malformed_graphml_gets_one_clear_error(tmp_path, text, message):
    path = tmp_path / "wm.graphml"
    path.write_text(text)
    with pytest.raises(RunFolderError) as caught:
        load_world_model(path)
    assert message in str(caught.value)
    assert len(str(caught.value)) < 400 and "\n" not in str(caught.value)


@pytest.mark.slow
def test_expat_itself_stops_entity_expansion():
    """Python 3.11's expat (2.4 and later) refuses the billion laughs on its own; xar refuses
    any DTD before it gets there, so that an older expat would not expand it either."""
    with pytest.raises(ElementTree.ParseError, match="amplification"):
        ElementTree.fromstring(LAUGHS)


@pytest.mark.slow
def test_a_folder_a_huge_file_and_compare_on_a_bad_file(tmp_path, monkeypatch):
    with pytest.raises(RunFolderError, match="a folder; allowed: a world model GraphML file"):
        load_world_model(tmp_path)
    good = tmp_path / "good.graphml"
    good.write_text(GRAPHML.format(EDGE))
    assert list(load_world_model(good).edges(keys=True)) == [((1, 2), (1, 3), "forward")]
    monkeypatch.setattr(io, "MAX_BYTES", 100)
    with pytest.raises(RunFolderError, match="over 100 bytes; allowed: a world model GraphML"):
        load_world_model(good)
    monkeypatch.undo()
    bad = tmp_path / "bad.graphml"
    bad.write_text(LAUGHS)
    done = xar("compare", good, bad, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.startswith("xar: error: ") and done.stderr.count("\n") == 1
    assert "a document type declaration" in done.stderr

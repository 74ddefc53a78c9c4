"""Reading a manifest (run/registry.py): a missing, empty or broken file is a ManifestError, and
``xar validate`` of every study's manifest imports no heavy library."""

import subprocess
import sys

import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ManifestError, match="no such manifest file"):
        load_manifest(tmp_path / "absent.yaml")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ManifestError, match="the manifest is empty"):
        load_manifest(empty)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ManifestError, match="not valid YAML"):
        load_manifest(bad)


@pytest.mark.slow
def test_validate_loads_no_heavy_library():
    """`xar validate` stays fast: no torch, SB3, scipy, sklearn, shap or matplotlib."""
    code = ("import sys; from xar_pipeline.run import load_manifest; "
            "[load_manifest(f'experiments/{n}.yaml') for n in ('paper', 'gridworld', "
            "'petrobot_survival', 'petrobot_preferences')]; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'stable_baselines3',"
            " 'scipy', 'sklearn', 'shap', 'matplotlib', 'karateclub', 'pandas'}))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.strip()
    assert loaded == "[]"

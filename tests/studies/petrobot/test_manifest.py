"""The pet robot's manifests: what ``parse_manifest`` refuses. (Each field's one-line error
through ``xar validate``: test_run.py's test_bad_manifests_get_one_line.)"""

import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import parse_manifest


@pytest.mark.parametrize("users, message", [
    ([{"name": "u" * 65, "favourite": ["shake"]}], r"users\[0\]\.name: got 'u+\.\.\. \(65 characters\)"),
    ([{"name": "Ann", "favourite": ["shake"]}, {"name": "ann", "favourite": ["turn"]}],
     r"users\[1\]\.name: got 'ann', which users\[0\]\.name already uses \('Ann'\)"),
])
def test_pet_robot_user_names_are_safe_file_names(users, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest({"name": "t", "env": {"id": "aibo_preferences"}, "users": users})

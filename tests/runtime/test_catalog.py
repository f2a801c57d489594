"""The object library: the built-in objects, object files in YAML or JSON, and bad files named by field."""

import json

import pytest
import yaml

from service.runtime.catalog import builtin_names, builtin_object, load_object, parse_object
from service.runtime.errors import ObjectFileError, RequestError


def test_the_four_objects_of_the_paper_are_built_in():
    assert builtin_names() == ("glass", "mug", "pitcher", "plate")
    mug = builtin_object("mug")
    assert [t.name for t in mug.human_grasps] == ["handle", "side_thumb_up", "side_thumb_down", "top", "bottom", "rim"]
    assert len(mug.user_study_goals) == 10
    for name in builtin_names():
        spec = builtin_object(name)
        assert len(spec.human_grasps) >= 3 and len(spec.robot_grasps) >= 1 and len(spec.goals) == 5


def test_an_object_file_in_json_loads_like_the_yaml_one(tmp_path):
    spec = builtin_object("glass")
    path = tmp_path / "my_glass.json"
    path.write_text(json.dumps(spec.model_dump(mode="json")))
    assert load_object(path) == spec


def mug_data() -> dict:
    return builtin_object("mug").model_dump(mode="json")


@pytest.mark.parametrize(
    ("edit", "where"),
    [
        (lambda d: d["human_grasps"][2]["Bw"].__setitem__(2, [0.1, -0.1]), r"human_grasps\.2\.Bw"),
        (lambda d: d["robot_grasps"][0]["T0_w"][0].__setitem__(0, 2.0), r"robot_grasps\.0\.T0_w"),
        (lambda d: d["goals"][0]["pose"]["position"].__setitem__("x", float("nan")), r"goals\.0\.pose\.position\.x"),
        (lambda d: d["goals"][0]["pose"].__setitem__("orientation", {"x": 0, "y": 0, "z": 0, "w": 0.5}), "quaternion"),
        (lambda d: d["human_grasps"][0].__setitem__("colour", "red"), r"human_grasps\.0\.colour"),
        (lambda d: d.__setitem__("human_grasps", []), "human_grasps"),
        (lambda d: d["shapes"][0].__setitem__("radius", -1), r"shapes\.0\.cylinder\.radius"),
    ],
)
def test_bad_object_files_give_an_error_naming_the_field(edit, where):
    data = mug_data()
    edit(data)
    with pytest.raises(ObjectFileError, match=where):
        parse_object(yaml.safe_dump(data), "bad_mug.yaml")


def test_unknown_objects_and_broken_files_are_named():
    with pytest.raises(RequestError, match="built-in objects") as error:
        builtin_object("teapot")
    assert error.value.location == ("object",)
    with pytest.raises(ObjectFileError, match="not valid YAML"):
        parse_object("name: [unclosed", "broken.yaml")

"""Topic maps: a vehicle's TOML parsed once; every bad value is one ConfigError naming its key."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from zsd_replay.errors import ConfigError
from zsd_replay.sources.ros.topic_map import (
    SpeedField,
    TimeSource,
    TopicMap,
    load_topic_map,
    parse_topic_map,
)

FULL = """
time = "header"

[camera]
topic = "/camera/left/image_raw/compressed"

[can]
topics = ["/can/from_can_bus", "/can1"]

[speed]
topic = "/vehicle/twist"
field = "twist.linear.x"
scale = 3.6
"""


def test_a_full_topic_map_parses_into_its_dataclass() -> None:
    got = parse_topic_map(FULL)
    assert got == TopicMap(
        camera_topic="/camera/left/image_raw/compressed",
        can_topics=("/can/from_can_bus", "/can1"),
        speed=SpeedField("/vehicle/twist", ("twist", "linear", "x"), 3.6),
        time=TimeSource.HEADER,
    )
    assert got.speed is not None and got.speed.path == "twist.linear.x"


def test_an_empty_topic_map_chooses_nothing() -> None:
    assert parse_topic_map("") == TopicMap()


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ('time = "wall"', "time = 'wall'"),
        ("colour = 1", "colour: unknown key"),
        ('[camera]\nname = "x"', "camera.name: unknown key"),
        ("[camera]\ntopic = 3", "camera.topic = 3"),
        ('[camera]\ntopic = "no spaces allowed"', "camera.topic = 'no spaces allowed'"),
        ('[can]\ntopics = "/can"', "can.topics = '/can'"),
        ("[can]\ntopics = [1]", "can.topics = 1"),
        ('[speed]\nfield = "twist.linear.x"', "speed.topic: missing"),
        ('[speed]\ntopic = "/t"', "speed.field: missing"),
        ('[speed]\ntopic = "/t"\nfield = "twist..x"', "speed.field = 'twist..x'"),
        ('[speed]\ntopic = "/t"\nfield = "x"\nscale = 0', "speed.scale = 0"),
        ('[speed]\ntopic = "/t"\nfield = "x"\nscale = -3.6', "speed.scale = -3.6"),
        ('[speed]\ntopic = "/t"\nfield = "x"\nscale = "3.6"', "speed.scale = '3.6'"),
        ('[speed]\ntopic = "/t"\nfield = "x"\nscale = nan', "speed.scale = nan"),
        ('[speed]\ntopic = "/t"\nfield = "x"\nscale = true', "speed.scale = True"),
        ("camera = 1", "camera = 1: must be a table"),
        ("[camera", "not valid TOML"),
    ],
)
def test_a_bad_value_is_one_line_naming_the_key(text: str, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_topic_map(text, source="truck.toml")
    message = str(info.value)
    assert message.startswith("truck.toml: ") and key in message, message
    assert "\n" not in message


def test_a_missing_file_names_its_path(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"none\.toml: cannot read the topic map"):
        load_topic_map(tmp_path / "none.toml")


@given(
    scale=st.floats(min_value=1e-6, max_value=1e6),
    field=st.from_regex(r"[a-z_]{1,8}(\.[a-z_]{1,8}){0,3}", fullmatch=True),
)
def test_any_positive_scale_and_dotted_field_is_kept(scale: float, field: str) -> None:
    got = parse_topic_map(f'[speed]\ntopic = "/s"\nfield = "{field}"\nscale = {scale!r}\n')
    assert got.speed == SpeedField("/s", tuple(field.split(".")), scale)


def test_the_readme_topic_map_example_parses() -> None:
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Recordings from ROS") :]
    block = section[
        section.index("```toml") + len("```toml") : section.index(
            "```", section.index("```toml") + 7
        )
    ]
    got = parse_topic_map(block, source="README.md")
    assert got.camera_topic == "/camera/left/image_raw/compressed"
    assert got.can_topics == ("/can/from_can_bus",)
    assert got.speed == SpeedField("/vehicle/twist", ("twist", "linear", "x"), 3.6)

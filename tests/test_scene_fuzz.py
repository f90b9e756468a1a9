"""Scene parsing under hypothesis: whatever JSON arrives, the only error is SceneError."""

from __future__ import annotations

import json
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.core.scene import Scene, SceneError, load_scene, scene_from_dict

FUZZ = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)

#: Numbers JSON can carry, including the ones float() and math.isfinite() choke on.
numbers = st.one_of(
    st.integers(),
    st.integers(min_value=10**300, max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -0.0, 1e-320, 1e308, -1e308, 5e-324]),
)
scalars = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=8))
json_values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=5)
    ),
    max_leaves=20,
)
vec3 = st.one_of(st.lists(numbers, min_size=3, max_size=3), json_values)

KEYS = ("version", "name", "workspace", "delta", "robot_radius", "start", "goal", "obstacles")
box = st.fixed_dictionaries({"type": st.just("box"), "center": vec3, "size": vec3})
cylinder = st.fixed_dictionaries(
    {"type": st.just("cylinder"), "center": vec3, "radius": numbers, "height": numbers}
)
obstacle = st.one_of(box, cylinder, json_values)
#: Scene-shaped objects: the right keys with arbitrary values, so parsing gets deep.
scene_like = st.fixed_dictionaries(
    {
        "workspace": vec3,
        "delta": st.one_of(numbers, json_values),
        "start": vec3,
        "goal": vec3,
    },
    optional={
        "version": st.one_of(st.just(1), json_values),
        "name": st.one_of(st.text(max_size=8), json_values),
        "robot_radius": st.one_of(numbers, json_values),
        "obstacles": st.one_of(st.lists(obstacle, max_size=4), json_values),
        "extra": json_values,
    },
)


def _parse(raw: object) -> None:
    try:
        scene = scene_from_dict(raw)
    except SceneError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        assert len(message) < 400, message  # one readable line, even for a huge value
        return
    assert isinstance(scene, Scene)
    assert all(math.isfinite(v) for v in (*scene.workspace, *scene.start, *scene.goal))


@FUZZ
@given(json_values)
def test_arbitrary_json_values_raise_only_scene_error(raw):
    _parse(raw)


@FUZZ
@given(scene_like)
def test_scene_shaped_objects_raise_only_scene_error(raw):
    _parse(raw)


@settings(max_examples=60, deadline=None, database=None)
@given(st.one_of(st.binary(max_size=64), scene_like.map(lambda r: json.dumps(r).encode())))
def test_scene_files_of_any_bytes_raise_only_scene_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "s.json"
    path.write_bytes(data)
    try:
        load_scene(path)
    except SceneError as exc:
        assert "\n" not in str(exc)


def test_known_escapes_are_scene_errors(tmp_path):
    # found by the fuzzing above: each used to escape as another exception type
    good = {"workspace": [3, 3, 3], "delta": 0.5, "start": [0, 1, 1], "goal": [3, 1, 1]}
    for raw, field in (
        ({**good, "delta": 10**400}, "delta"),  # OverflowError from math.isfinite
        ({**good, "workspace": [1e308, 1e308, 1e308], "delta": 1e-308}, "workspace"),  # round(inf)
    ):
        try:
            scene_from_dict(raw)
        except SceneError as exc:
            assert str(exc).startswith(f"{field}:"), exc
        else:
            raise AssertionError(f"{raw} was accepted")
    for data, what in ((b"\xff\xfe{", "UTF-8"), (b"[" * 100_000, "nested")):
        (tmp_path / "s.json").write_bytes(data)
        try:
            load_scene(tmp_path / "s.json")
        except SceneError as exc:
            assert what in str(exc), exc
        else:
            raise AssertionError(f"{data[:10]!r} was accepted")

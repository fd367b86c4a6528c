"""Forward kinematics vectorized over a population, against yourdfpy's own scene graph; SRDF groups and pairs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from curveplan.errors import ConfigError
from curveplan_builtins.manipulator.kinematics import Kinematics, load_urdf
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.manipulator.srdf import group_joints, read_srdf
from curveplan_builtins.robots import builtin_robot

PANDA = builtin_robot("panda")


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.builtin("panda")


@pytest.fixture(scope="module")
def scene_graph() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(str(PANDA.urdf), load_meshes=False, build_scene_graph=True)


unit = arrays(np.float64, (3, 7), elements=st.floats(0.0, 1.0))


@settings(max_examples=30, deadline=None)
@given(u=unit)
def test_panda_fk_matches_yourdfpy_scene_graph(panda: RobotModel, scene_graph: yourdfpy.URDF, u: np.ndarray) -> None:
    q = panda.lower + u * (panda.upper - panda.lower)
    T = panda.kinematics.link_transforms(q)
    assert T.shape == (3, len(panda.kinematics.link_names), 4, 4)
    for p in range(3):
        scene_graph.update_cfg(q[p])
        for i, link in enumerate(panda.kinematics.link_names):
            # 1e-7, not 1e-9: the shared scene graph keeps an earlier example's transforms when the joints move
            # by about 1e-9 (hypothesis found q 5.9e-9 from the limit answered as at the limit)
            np.testing.assert_allclose(T[p, i], scene_graph.get_transform(link), atol=1e-7)


def test_panda_group_limits_and_spheres(panda: RobotModel) -> None:
    assert panda.kinematics.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_allclose(panda.lower, [-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671])
    np.testing.assert_allclose(panda.upper, [2.9671, 1.8326, 2.9671, 0.0873, 2.9671, 3.8223, 2.9671])
    assert len(panda.sphere_radius) == 59
    assert panda.kinematics.link_names[panda.tip] == "panda_link8"
    names = panda.kinematics.link_names
    pairs = {frozenset((names[a], names[b])) for a, b in panda.self_pairs}
    assert frozenset(("panda_link1", "panda_link2")) not in pairs  # adjacent, disabled in the SRDF
    assert frozenset(("panda_link0", "panda_hand")) in pairs


def test_spheres_and_end_effector_follow_the_link_transforms(panda: RobotModel) -> None:
    q = np.random.default_rng(1).uniform(panda.lower, panda.upper, (4, 5, 7))
    centers = panda.spheres(q)
    assert centers.shape == (4, 5, 59, 3)
    T = panda.kinematics.link_transforms(q[2, 3])
    for s in range(59):  # every sphere, posed by its own link (spheres() computes them per link at once)
        expected = T[panda.sphere_link[s]] @ np.r_[panda.sphere_center[s], 1.0]
        np.testing.assert_allclose(centers[2, 3, s], expected[:3], atol=1e-12)
    rows = panda.kinematics.link_rows(q[1])  # (links, 5, 3, 4): the poses' top rows, link-major
    np.testing.assert_array_equal(rows.transpose(1, 0, 2, 3), panda.kinematics.link_transforms(q[1])[:, :, :3])
    np.testing.assert_allclose(panda.end_effector(q)[2, 3], T[panda.tip, :3, 3])
    # at the zero configuration the flange is straight above the base: 0.333 + 0.316 + 0.384 - 0.107 ... (URDF)
    zero = panda.kinematics.link_transforms(np.zeros(7))[panda.tip, :3, 3]
    np.testing.assert_allclose(zero, [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-9)


TOY = """<robot name="toy">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="spin" type="continuous"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.2 0" rpy="0 0.5 0.1"/><axis xyz="1 0 0"/></joint>
  <joint name="twin" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="spin" multiplier="0.5" offset="0.1"/></joint>
  <joint name="weld" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0.05 0 0" rpy="0 0 1"/></joint>
</robot>"""


@settings(max_examples=25, deadline=None)
@given(q=arrays(np.float64, (2, 2), elements=st.floats(-0.5, 0.5)))
def test_prismatic_continuous_mimic_fixed_match_yourdfpy(tmp_path_factory: pytest.TempPathFactory,
                                                        q: np.ndarray) -> None:
    path = tmp_path_factory.mktemp("toy") / "toy.urdf"
    path.write_text(TOY)
    kin = Kinematics(load_urdf(path), ["slide", "spin"])
    reference = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    T = kin.link_transforms(q)
    np.testing.assert_allclose(kin.lower, [-0.5, -np.pi])
    for p in range(2):
        reference.update_cfg(q[p])
        for i, link in enumerate(kin.link_names):
            np.testing.assert_allclose(T[p, i], reference.get_transform(link), atol=1e-9)


def test_srdf_groups_and_disabled_pairs() -> None:
    srdf = read_srdf(PANDA.srdf)
    assert set(srdf.groups) >= {"panda_arm", "hand", "panda_arm_hand"}
    assert srdf.is_disabled("panda_link1", "panda_link0") and not srdf.is_disabled("panda_link0", "panda_hand")
    urdf = load_urdf(PANDA.urdf)
    assert group_joints(srdf, "panda_arm", urdf) == [f"panda_joint{i}" for i in range(1, 8)]
    # the hand's finger joints are fixed in this URDF: the group has no moving joint
    with pytest.raises(ConfigError, match="no moving joint"):
        group_joints(srdf, "hand", urdf)
    with pytest.raises(ConfigError, match="no planning group 'arm'; groups: hand, panda_arm"):
        srdf.group("arm")


@pytest.mark.parametrize("text, key", [
    ("<robot><group name='g'><chain base_link='panda_link0'/></group></robot>", "group[g].chain.tip_link"),
    ("<robot><disable_collisions link1='a'/></robot>", "disable_collisions.link2"),
    ("<robot><group name='g'", "srdf"),
])
def test_broken_srdf_names_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "broken.srdf"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        read_srdf(path)
    assert info.value.key == key and str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_or_broken_urdf_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no URDF file"):
        load_urdf(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("not xml at all")
    with pytest.raises(ConfigError) as info:
        load_urdf(bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)
    dangling = tmp_path / "dangling.urdf"
    dangling.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
                        "<child link='zz'/><axis xyz='0 0 1'/></joint></robot>")
    with pytest.raises(ConfigError, match="joint\\[j\\]: link 'zz' is not in the URDF"):
        Kinematics(load_urdf(dangling), ["j"])

"""Python API of the strength model (MODEL.md section 3, docs/STRENGTH.md)."""

import math

import numpy as np
import pytest

import halfjoint

DEG = math.pi / 180.0

REQUIRED = [
    "shoulder_flexion",
    "shoulder_extension",
    "shoulder_abduction",
    "shoulder_adduction",
    "elbow_flexion",
    "elbow_extension",
    "wrist_flexion",
    "wrist_extension",
    "neck_flexion",
    "neck_extension",
    "trunk_flexion",
    "trunk_extension",
    "hip_flexion",
    "hip_extension",
    "knee_flexion",
    "knee_extension",
    "ankle_dorsiflexion",
    "ankle_plantarflexion",
    "generic",
]


def arm():
    """Torso, upper arm hanging with a flexion dof about X, forearm with an elbow dof.

    Half-joints: 0/1 shoulder +/-, 2/3 elbow +/-."""
    sk = halfjoint.Skeleton()
    sk.add_bone("torso", -1, (0, 0, 1.0), (0, 0, 1.4), [], mass=30.0)
    sk.add_bone("upper_arm", 0, (0, 0, 1.4), (0, 0, 1.12), [(1, 0, 0)], mass=2.0)
    sk.add_bone("forearm", 1, (0, 0, 1.12), (0, 0, 0.85), [(1, 0, 0)], mass=1.5)
    return sk


def arm_model(sk):
    sm = halfjoint.StrengthModel(sk)
    sm.assign(("upper_arm", 0, "+"), "shoulder_flexion")  # bones auto: (upper_arm, forearm)
    sm.assign(1, "shoulder_extension", bones=("upper_arm", "forearm"))
    sm.assign(("forearm", 0, "+"), "elbow_flexion")  # bones auto: (upper_arm, forearm)
    sm.assign(3, "elbow_extension")
    return sm


def test_strength_table_rows_have_all_columns():
    rows = halfjoint.strength_table()
    keys = {"action", "sex", "model", "base", "p1", "p2", "p3", "p4", "source", "assumed"}
    for row in rows:
        assert keys <= row.keys()
        assert isinstance(row["assumed"], bool)
        assert row["source"]
    pairs = {(r["action"], r["sex"]) for r in rows}
    for action in REQUIRED:
        assert (action, "male") in pairs and (action, "female") in pairs, action
    generic = [r for r in rows if r["action"] == "generic"]
    assert all(r["assumed"] for r in generic)
    elbow = next(r for r in rows if r["action"] == "elbow_flexion" and r["sex"] == "male")
    assert elbow["model"] == "cosine" and elbow["p1"] == 69.5 and not elbow["assumed"]
    assert elbow["p2"] == 60.0
    ext = next(r for r in rows if r["action"] == "elbow_extension" and r["sex"] == "male")
    assert ext["base"] == "elbow_flexion" and ext["p3"] is None


def test_chaffin_and_tsunoda_through_geometry():
    sk = arm()
    sm = arm_model(sk)
    assert sm.actions == [
        "shoulder_flexion",
        "shoulder_extension",
        "elbow_flexion",
        "elbow_extension",
    ]
    assert sm.assignment(0)["bones"] == ("upper_arm", "forearm")
    assert sm.assignment(2)["bones"] == ("upper_arm", "forearm")
    # Arm horizontal forward, elbow straight: 84.0 (Chaffin check value).
    sk.set_angles([90 * DEG, 0.0])
    out = sm.evaluate(sk)
    assert out["st0"][0] == pytest.approx(84.0, abs=0.1)
    assert out["st0"][1] == pytest.approx(1.4 * out["st0"][0])
    assert not out["assumed"].any()
    # Elbow at 60 deg of flexion: the Tsunoda peak for men; aE = 120.
    sk.set_angles([0.0, 60 * DEG])
    out = sm.evaluate(sk)
    assert out["st0"][2] == pytest.approx(69.5)
    assert out["st0"][0] == pytest.approx((227.338 + 0.525 * 120) * 0.2845)
    sm.set_population(sex="female")
    sk.set_angles([0.0, 90 * DEG])
    assert sm.evaluate(sk)["st0"][2] == pytest.approx(35.4)
    sk.set_angles([90 * DEG, 0.0])
    assert sm.evaluate(sk)["st0"][0] == pytest.approx(44.1, abs=0.1)


def test_population_fatigue_and_percent_capable():
    sk = arm()
    sm = arm_model(sk)
    sk.set_angles([0.3, 60 * DEG])
    base = sm.evaluate(sk)["st0"]
    sm.set_population(sex="male", percentile=95.0, scale=0.9)
    assert sm.population["percentile_scale"] == pytest.approx(1.4556, abs=5e-4)
    f = np.array([0.0, 0.4, 0.7, 1.0])
    out = sm.evaluate(sk, fatigue=f)
    np.testing.assert_allclose(out["st0"], base * halfjoint.percentile_scale(95.0) * 0.9)
    np.testing.assert_allclose(out["strength"], out["st0"] * halfjoint.strength_decrement(f))
    # 50 % capable when the torque is the population mean at this posture and fatigue.
    pc = sm.percent_capable(sk, out["mean_strength"], fatigue=f)
    np.testing.assert_allclose(pc, 50.0)
    pc0 = sm.percent_capable(sk, np.zeros(4))
    assert (pc0 > 99.9).all()


def test_module_functions():
    assert halfjoint.percentile_scale(5.0) == pytest.approx(0.5444, abs=5e-4)
    assert halfjoint.percentile_scale(50.0) == 1.0
    np.testing.assert_allclose(
        halfjoint.percentile_scale(np.array([5.0, 95.0])), [0.5444, 1.4556], atol=5e-4
    )
    np.testing.assert_allclose(
        halfjoint.strength_decrement([0.0, 0.4, 1.0, 2.0]), [1.0, 1.0, 0.7, 0.7]
    )
    assert halfjoint.normal_quantile(0.975) == pytest.approx(1.959963984540054, rel=1e-13)
    assert halfjoint.normal_cdf(0.0) == 0.5


def test_constant_reset_and_hip_with_dof_offset():
    sk = halfjoint.Skeleton()
    sk.add_bone("pelvis", -1, (0, 0, 1.0), (0, 0, 1.2), [])
    sk.add_bone("thigh", 0, (0, 0, 0.95), (0, 0, 0.5), [(1, 0, 0)])
    sm = halfjoint.StrengthModel(sk)
    assert sm.actions == ["generic", "generic"]
    assert sm.assumed.all()
    sm.assign(1, "hip_extension", dof=("thigh", 0), offset_deg=180.0)
    sk.set_angles([53.3997 * DEG])
    assert sm.evaluate(sk)["st0"][1] == pytest.approx(207.0, abs=1.0)
    sm.set_population(body_mass=90.0, height=1.9)
    assert sm.evaluate(sk)["st0"][1] == pytest.approx(0.161 * 90 * 9.81 * 1.9, rel=1e-6)
    sm.set_constant(0, 55.0)
    out = sm.evaluate(sk)
    assert out["st0"][0] == pytest.approx(55.0)
    assert sm.actions[0] == "constant" and not out["assumed"][0]
    sm.reset(0)
    assert sm.actions[0] == "generic"
    # Bones added after the model was made become generic half-joints.
    sk.add_bone("shank", 1, (0, 0, 0.5), (0, 0, 0.07), [(1, 0, 0)])
    out = sm.evaluate(sk)
    assert out["st0"].shape == (4,)
    assert sm.actions[2:] == ["generic", "generic"]


def test_user_table_file_and_text(tmp_path):
    text = (
        "action,sex,model,p1,p2,p3,p4,source,assumed\n"
        "generic,male,constant,10,,,,mine,1\n"
        "generic,female,constant,8,,,,mine,1\n"
        "grip,male,constant,40,,,,my lab,0\n"
    )
    path = tmp_path / "mine.csv"
    path.write_text(text)
    sk = arm()
    sm = halfjoint.StrengthModel(sk, str(path))
    sm.assign(0, "grip")
    sk.set_angles([0.0, 0.0])
    np.testing.assert_allclose(sm.evaluate(sk)["st0"], [40.0, 10.0, 10.0, 10.0])
    assert sm.sources[0] == "my lab"
    sm2 = halfjoint.StrengthModel(sk, table_text=text)
    assert sm2.table_actions == ["generic", "grip"]
    assert len(halfjoint.strength_table(path)) == 3
    assert halfjoint.strength_table(text=text)[2]["p1"] == 40.0
    bad = tmp_path / "bad.csv"
    bad.write_text(text + "x,male,constant,abc,,,,s,0\n")
    with pytest.raises(ValueError, match=r"bad\.csv', line 5, column 4 \(p1\)"):
        halfjoint.StrengthModel(sk, bad)
    with pytest.raises(ValueError, match="cannot open"):
        halfjoint.strength_table("/nonexistent/table.csv")
    with pytest.raises(ValueError, match="not both"):
        halfjoint.StrengthModel(sk, path, table_text=text)


def test_errors_name_the_argument():
    sk = arm()
    sm = halfjoint.StrengthModel(sk)
    with pytest.raises(ValueError, match="unknown action 'elbow_twirl'"):
        sm.assign(2, "elbow_twirl")
    with pytest.raises(ValueError, match=r"half-joint 2 \(bone 'forearm', axis 0, \+\)"):
        sm.assign(2, "elbow_twirl")
    with pytest.raises(ValueError, match="half-joint index 9 out of range"):
        sm.assign(9, "elbow_flexion")
    with pytest.raises(ValueError, match="half_joint: direction"):
        sm.assign(("forearm", 0, "up"), "elbow_flexion")
    with pytest.raises(ValueError, match="bones\\[1\\] \\(distal\\): unknown bone 'hand'"):
        sm.assign(2, "elbow_flexion", bones=("upper_arm", "hand"))
    with pytest.raises(ValueError, match="bone index 7 out of range"):
        sm.assign(2, "elbow_flexion", bones=(1, 7))
    with pytest.raises(ValueError, match="bones: expected"):
        sm.assign(2, "elbow_flexion", bones="forearm")
    with pytest.raises(ValueError, match="dof: bone 'forearm' has no axis 2"):
        sm.assign(2, "elbow_flexion", dof=("forearm", 2))
    with pytest.raises(ValueError, match="dof index 5 out of range"):
        sm.assign(2, "elbow_flexion", dof=5)
    with pytest.raises(ValueError, match="sign"):
        sm.assign(2, "elbow_flexion", sign=0.5)
    with pytest.raises(ValueError, match="scale"):
        sm.assign(2, "elbow_flexion", scale=-1.0)
    with pytest.raises(ValueError, match="constant strength"):
        sm.set_constant(2, 0.0)
    with pytest.raises(ValueError, match="has 0 children"):
        sm.assign(2, "shoulder_flexion")
    with pytest.raises(ValueError, match="unknown sex 'robot'"):
        sm.set_population(sex="robot")
    with pytest.raises(ValueError, match="percentile"):
        sm.set_population(percentile=100.0)
    with pytest.raises(ValueError, match="percentile"):
        halfjoint.percentile_scale(0.0)
    with pytest.raises(ValueError, match="scale"):
        sm.set_population(scale=float("nan"))
    with pytest.raises(ValueError, match="body_mass"):
        sm.set_population(body_mass=-70.0)
    with pytest.raises(ValueError, match="height"):
        sm.set_population(height=0.0)
    with pytest.raises(ValueError, match="fatigue: expected 4 values"):
        sm.evaluate(sk, fatigue=[0.1, 0.2])
    with pytest.raises(ValueError, match="torque: expected 4 values"):
        sm.percent_capable(sk, [1.0])
    with pytest.raises(ValueError, match="gravity"):
        sm.set_gravity((0, 0, 0))
    # Gravity as the proximal reference is accepted for angle actions.
    sm.assign(2, "elbow_flexion", bones=("gravity", "forearm"))
    assert sm.assignment(2)["bones"] == ("gravity", "forearm")

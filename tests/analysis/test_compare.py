"""A/B comparison (game/analysis/compare.py): name matching, times, errors, alignment.

Hand-built skeletons (tests/builders.py) give exact answers; the real checks
run on copies of assets/models/01_01.bvh whose motion is edited as text
(one rotation channel at one frame, the root's position or its outermost
rotation channel over the whole clip), so the expected error follows
from the BVH channel maths:

    a joint's local rotation is R = Rz(z) Ry(y) Rx(x) (channels Z Y X), so
    adding d to its Xrotation at frame k makes it R Rx(d): its child at
    offset o moves by |(Rx(d) - I) o| = 2 sin(d/2) |(o_y, o_z)| at that
    frame only, and no other joint moves.
"""
import os

import numpy as np
import pytest

from game.analysis import compare
from game.core.errors import ModelError

import builders
import fbx_fixture

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")
TOE_END_OFFSET = (0.0, -0.0, 1.18966)      # End Site OFFSET under LeftToeBase in 01_01.bvh


# --- BVH text editing -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bvh_a():
    from game.io.load import load_model
    return load_model(BVH)


def edited(tmp_path, name, edit):
    """Load a copy of 01_01.bvh with ``edit(columns, frames)`` applied to its motion."""
    from game.io.load import load_model
    return load_model(builders.edited_bvh(BVH, tmp_path / name, edit))


# --- names ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, normal", [
    ("Hips", "hips"),
    ("HIPS", "hips"),
    ("mixamorig:Hips", "hips"),
    ("mixamorig1:LeftUpLeg", "leftupleg"),
    ("mixamorig_LeftHand", "lefthand"),
    ("mixamorig2_LeftHand", "lefthand"),
    ("Character1:Hips", "hips"),
    ("a:b:Spine", "spine"),
    ("|root|Hips", "hips"),
    ("Bip01 L Thigh", "lthigh"),
    ("Bip001_Pelvis", "pelvis"),
    ("Bip01", "bip01"),                              # the biped's root itself: no separator after
    ("DEF-upper_arm.L", "upperarml"),
    ("ORG-upper_arm.L", "orgupperarml"),             # kept: Rigify's ORG- must not meet its DEF-
    ("mixamorig:DEF-Spine", "spine"),
    ("Left_Up-Leg", "leftupleg"),
    ("left up leg", "leftupleg"),
    ("LeftUpLeg", "leftupleg"),
    ("_Hips_", "hips"),
    ("EndSite_LeftToeBase", "endsitelefttoebase"),
    ("EndSite_mixamorig:LeftToeBase", "endsitelefttoebase"),   # assimp's BVH end site follows its joint
    ("mixamorig:", "mixamorig"),                     # a step that would leave nothing is skipped
    ("DEF-", "def"),
    ("", ""),
])
def test_normalise_name(name, normal):
    assert compare.normalise_name(name) == normal


def named(names, parents=None, hidden=()):
    """A model with a chain (or ``parents``) of joints called ``names``, 1 apart on x."""
    parents = list(range(-1, len(names) - 1)) if parents is None else parents
    skel = builders.skeleton(parents, [[1.0, 0, 0]] * len(names), names=list(names))
    skel.hidden[list(hidden)] = True
    return builders.model(skel, [builders.clip(1.0)])


def test_matching_folds_helpers_and_ignores_case_and_prefixes():
    a = named(["Arm_$AssimpFbx$_Translation", "Arm_$AssimpFbx$_Rotation", "Arm", "Hand"], hidden=[0, 1])
    b = named(["mixamorig:arm", "mixamorig:HAND", "Extra"])
    matching = compare.match_joints(a, b)
    assert matching.pairs() == [["Arm", "mixamorig:arm"], ["Hand", "mixamorig:HAND"]]
    assert matching.joints_a.tolist() == [2, 3] and matching.joints_b.tolist() == [0, 1]
    assert matching.unmatched_a == []                          # the helpers are not reported
    assert [(u.joint, u.name) for u in matching.unmatched_b] == [(2, "Extra")]
    assert "A has no joint named like it ('extra')" in matching.unmatched_b[0].reason
    assert matching.root == 0


def test_duplicate_names_match_the_first_and_report_the_rest():
    a = named(["Hips", "hips", "Spine", "Head"])
    b = named(["HIPS", "Spine", "spine"])
    matching = compare.match_joints(a, b)
    assert matching.pairs() == [["Hips", "HIPS"], ["Spine", "Spine"]]
    assert [(u.name, u.reason) for u in matching.unmatched_a] == [
        ("hips", "its name reads 'hips' like Hips's, which comes first and is used"),
        ("Head", "B has no joint named like it ('head')")]
    assert [u.name for u in matching.unmatched_b] == ["spine"]
    assert "like Spine's" in matching.unmatched_b[0].reason


def test_the_alignment_root_is_the_shallowest_matched_joint():
    """Prop (unmatched) is A's first root; the helper above Hips does not count
    as a level, so Hips (depth 0) beats Other (depth 0, later in order) and Spine."""
    #   Prop      Hips_$AssimpFbx$_Translation (hidden)
    #               Hips
    #                 Spine
    #   Other
    a = named(["Prop", "Hips_$AssimpFbx$_Translation", "Hips", "Spine", "Other"],
              parents=[-1, -1, 1, 2, -1], hidden=[1])
    b = named(["Spine", "Other", "Hips"], parents=[-1, 0, 0])
    matching = compare.match_joints(a, b)
    assert matching.names_a == ["Hips", "Spine", "Other"]
    assert compare.visible_depths(a).tolist() == [0, 0, 0, 1, 0]
    assert matching.root == 0


def test_matching_on_an_fbx_with_helper_nodes(tmp_path):
    from game.io.load import load_model
    path = tmp_path / "pivots.fbx"
    fbx_fixture.write_pivot_fbx(str(path))
    fbx = load_model(str(path))
    assert fbx.skeleton.hidden.sum() > 10                     # the fixture's helper chain
    other = named(["ARM", "mixamorig:Hand", "tip"])
    matching = compare.match_joints(fbx, other)
    assert matching.pairs() == [["Arm", "ARM"], ["Hand", "mixamorig:Hand"], ["Tip", "tip"]]
    assert matching.unmatched_a == matching.unmatched_b == []
    report = compare.compare(fbx, 0, fbx, 0, align="rigid")   # itself, helpers and all
    assert report.max_error < 1e-9
    assert report.times[-1] == pytest.approx(2.5) and len(report.times) == 76      # every 1/30 s


# --- times ----------------------------------------------------------------------------------------

def timed(duration):
    return builders.model(builders.skeleton([-1], [[0.0, 0, 0]]), [builders.clip(duration)])


def test_comparison_times_over_the_shorter_clip():
    a, b = timed(2.0), timed(1.5)
    assert compare.comparison_times(a, 0, b, 0, fps=2) == [0.0, 0.5, 1.0, 1.5]
    assert compare.comparison_times(b, 0, a, 0, fps=2) == [0.0, 0.5, 1.0, 1.5]
    assert compare.comparison_times(timed(1.0), 0, a, 0, fps=3) == pytest.approx([0, 1 / 3, 2 / 3, 1.0])
    default = compare.comparison_times(a, 0, b, 0)           # A's frame step: 1/25 s (builders' rate)
    assert len(default) == 38 and default[1] == pytest.approx(0.04) and default[-1] == pytest.approx(1.48)
    assert compare.comparison_times(a, 0, b, 0, times=[-1, 0.7, 9, 0.7]) == [0.0, 0.7, 1.5, 0.7]


def test_a_rest_pose_does_not_limit_the_span():
    a, b = timed(2.0), timed(1.5)
    assert compare.comparison_times(a, 0, b, -1, fps=1) == [0.0, 1.0, 2.0]
    assert compare.comparison_times(a, -1, b, -1, fps=1) == [0.0]
    assert compare.comparison_times(a, -1, b, -1, times=[3.0]) == [0.0]


@pytest.mark.parametrize("kwargs, message", [
    ({"times": [1.0], "fps": 2.0}, "not both"),
    ({"fps": 0.0}, "positive"),
    ({"fps": -3.0}, "positive"),
    ({"fps": float("nan")}, "positive"),
    ({"fps": 1e6}, "at most 100000"),
    ({"times": []}, "no times"),
])
def test_bad_times(kwargs, message):
    with pytest.raises(ValueError, match=message):
        compare.comparison_times(timed(2.0), 0, timed(1.5), 0, **kwargs)


# --- errors on hand-built skeletons (exact) -------------------------------------------------------

def arm(rotation_keys=None, translation=(0.0, 0, 0), root_base=None, joints=2):
    """A chain j0 (at ``translation``) -> j1 -> ... 1 apart on x; j0's
    rotation keys ``(times, quaternions)`` over a 1 s clip."""
    skel = builders.skeleton(list(range(-1, joints - 1)), [translation] + [[1.0, 0, 0]] * (joints - 1),
                             root_base=root_base)
    rotation = {0: rotation_keys} if rotation_keys else None
    return builders.model(skel, [builders.clip(1.0, rotation=rotation)])


def test_a_turning_arm_against_a_still_one():
    still = arm()
    turning = arm(([0.0, 1.0], [builders.axis_angle([0, 0, 1], 0), builders.axis_angle([0, 0, 1], 90)]))
    report = compare.compare(still, 0, turning, 0, times=[0.0, 0.5, 1.0])
    # j0 stays at the origin; j1 is 2 sin(angle / 2) from (1, 0, 0) at 0, 45 and 90 degrees
    expected = [[0.0, 0.0], [0.0, 2 * np.sin(np.radians(22.5))], [0.0, np.sqrt(2.0)]]
    assert report.errors == pytest.approx(np.array(expected), abs=1e-12)
    assert report.per_time_max == pytest.approx([0.0, 2 * np.sin(np.radians(22.5)), np.sqrt(2.0)])
    assert report.per_joint_max == pytest.approx([0.0, np.sqrt(2.0)])
    assert report.max_error == pytest.approx(np.sqrt(2.0))
    assert (report.max_time, report.max_joint) == (1.0, "j1")
    assert report.median_error == pytest.approx(np.median(np.array(expected)))
    assert report.skeleton_size == pytest.approx(1.0)          # A's box: (0,0,0)..(1,0,0)
    assert report.relative(report.max_error) == pytest.approx(np.sqrt(2.0))
    # root alignment: the roots already coincide; rigid: two points always fit
    assert compare.compare(still, 0, turning, 0, [1.0], "root").max_error == pytest.approx(np.sqrt(2.0))
    assert compare.compare(still, 0, turning, 0, [0.5, 1.0], "rigid").max_error < 1e-12


def test_error_at_one_time_per_joint_of_a():
    a = named(["Root_$AssimpFbx$_Translation", "Root", "Tip", "Spare"], hidden=[0])
    still, turning = arm(), arm(([0.0, 1.0], [builders.axis_angle([0, 0, 1], 0),
                                               builders.axis_angle([0, 0, 1], 90)]))
    comparison = compare.Comparison(still, 0, turning, 0)
    assert comparison.error_at(1.0) == pytest.approx([0.0, np.sqrt(2.0)])
    assert comparison.error_at(7.0) == pytest.approx([0.0, np.sqrt(2.0)])     # clamped to the span
    report = compare.compare(still, 0, turning, 0, times=[0.0, 1.0])
    assert report.error_at(0.4) == pytest.approx([0.0, 0.0])                  # nearest sample: 0
    assert report.error_at(0.6) == pytest.approx([0.0, np.sqrt(2.0)])
    # unmatched and hidden joints of A are NaN (B folds a helper too)
    b = named(["Other_$AssimpFbx$_Translation", "root", "TIP"], hidden=[0])
    errors = compare.Comparison(a, 0, b, 0).error_at(0.0)
    assert errors.shape == (4,) and np.isnan(errors[[0, 3]]).all()
    assert errors[1:3] == pytest.approx([0.0, 0.0])


def test_root_alignment_removes_a_constant_offset_exactly():
    still = arm(joints=3)
    moved = arm(translation=(3.0, 4.0, 0.0), joints=3)
    assert compare.compare(still, 0, moved, 0, [0.0, 1.0]).errors == pytest.approx(np.full((2, 3), 5.0))
    assert np.array_equal(compare.compare(still, 0, moved, 0, [0.0, 1.0], "root").errors, np.zeros((2, 3)))


def test_rigid_alignment_removes_a_constant_rotation():
    """A bent chain (not coplanar: its second joint turns about x) against
    the same chain turned 70 degrees about (1, 2, 3) and moved."""
    bend = ([0.0, 1.0], [builders.axis_angle([1, 0, 0], 10), builders.axis_angle([1, 0, 0], 80)])
    skel_a = builders.skeleton([-1, 0, 1, 2], [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    place = np.eye(4)
    place[:3, :3] = _matrix(builders.axis_angle([1, 2, 3], 70))
    place[:3, 3] = [5.0, -2.0, 1.0]
    skel_b = builders.skeleton([-1, 0, 1, 2], [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], root_base=place)
    clip = builders.clip(1.0, rotation={2: bend})
    a, b = builders.model(skel_a, [clip]), builders.model(skel_b, [clip])
    times = [0.0, 0.5, 1.0]
    assert compare.compare(a, 0, b, 0, times).max_error > 1.0
    assert compare.compare(a, 0, b, 0, times, "root").max_error > 1.0
    assert compare.compare(a, 0, b, 0, times, "rigid").max_error < 1e-12


def _matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_rigid_fit_recovers_the_rotation_and_excludes_reflections():
    rng = np.random.default_rng(14)
    pa = rng.normal(size=(2, 6, 3))
    rotation = _matrix(builders.axis_angle([0.3, -1, 0.5], 123))
    pb = np.einsum("ij,tmj->tmi", rotation.T, pa) + [1.0, 2.0, 3.0]           # pa = R (pb - shift)
    found, shift = compare.rigid_fit(pa, pb)
    assert found == pytest.approx(np.stack([rotation] * 2), abs=1e-12)
    assert np.linalg.det(found) == pytest.approx([1.0, 1.0])
    assert compare.align_rigid(pa, pb) == pytest.approx(pa, abs=1e-12)
    mirrored = pa * [-1.0, 1.0, 1.0]                                       # no rotation makes it
    fit, _ = compare.rigid_fit(pa, mirrored)
    assert np.linalg.det(fit) == pytest.approx([1.0, 1.0])
    assert np.abs(compare.align_rigid(pa, mirrored) - pa).max() > 0.1
    one = compare.align_rigid(pa[:, :1], pa[:, :1] + 7.0)                  # one joint: a translation
    assert one == pytest.approx(pa[:, :1])


def test_no_matched_joint_is_one_error_naming_both():
    a = builders.model(builders.skeleton([-1], [[0.0, 0, 0]], names=["Hips"]), source="a.bvh")
    b = builders.model(builders.skeleton([-1], [[0.0, 0, 0]], names=["Armature"]), source="b.fbx")
    with pytest.raises(ModelError) as error:
        compare.compare(a, -1, b, -1)
    assert str(error.value).startswith("a.bvh: no joint matches a joint of b.fbx")
    assert "A has Hips; B has Armature" in str(error.value)
    with pytest.raises(ValueError, match="align must be one of none, root, rigid"):
        compare.Comparison(a, -1, a, -1, align="scale")


# --- 01_01.bvh against edited copies -----------------------------------------------------------------

def test_a_model_against_itself_is_zero_everywhere(bvh_a):
    report = compare.compare(bvh_a, 0, bvh_a, 0)
    assert report.errors.shape == (2752, 38)                   # every frame, every visible joint
    assert np.array_equal(report.errors, np.zeros((2752, 38)))
    assert report.max_error == 0.0 and report.median_error == 0.0
    assert report.skeleton_size > 10
    assert compare.compare(bvh_a, 0, bvh_a, 0, [0.0, 5.0], "rigid").max_error < 1e-9


def test_one_rotation_key_changed_shows_at_its_joint_and_time(bvh_a, tmp_path):
    frame, degrees = 1000, 30.0

    def turn_toe(columns, frames):
        frames[frame, columns["LeftToeBase"]["Xrotation"]] += degrees

    b = edited(tmp_path, "toe.bvh", turn_toe)
    report = compare.compare(bvh_a, 0, b, 0)
    step = compare.frame_step(bvh_a, 0)
    expected = 2 * np.sin(np.radians(degrees / 2)) * np.hypot(*TOE_END_OFFSET[1:])
    assert report.max_error == pytest.approx(expected, abs=1e-4)
    assert report.max_joint == "EndSite_LeftToeBase"
    assert report.max_time == pytest.approx(frame * step)
    others = np.delete(report.per_time_max, frame)
    assert others.max() < 1e-9                                 # no other frame moves
    columns = np.flatnonzero(report.per_joint_max > 1e-9)
    assert [report.matching.names_a[m] for m in columns] == ["EndSite_LeftToeBase"]
    assert report.median_error < 1e-9


def test_root_alignment_removes_a_shifted_root(bvh_a, tmp_path):
    offset = np.array([10.0, -5.0, 3.0])

    def shift(columns, frames):
        hips = columns["Hips"]
        frames[:, [hips["Xposition"], hips["Yposition"], hips["Zposition"]]] += offset

    b = edited(tmp_path, "shift.bvh", shift)
    times = compare.comparison_times(bvh_a, 0, b, 0, fps=10)
    plain = compare.compare(bvh_a, 0, b, 0, times)
    assert plain.errors == pytest.approx(np.full(plain.errors.shape, np.linalg.norm(offset)), abs=1e-4)
    aligned = compare.compare(bvh_a, 0, b, 0, times, "root")
    assert aligned.max_error < 1e-5
    assert aligned.matching.names_a[aligned.matching.root] == "Hips"


def test_rigid_alignment_removes_a_turned_character(bvh_a, tmp_path):
    """Adding 40 degrees to the Hips' Zrotation (the outermost of Z Y X) and
    turning its position by Rz(40) turns the whole character about z."""
    angle = np.radians(40.0)
    turn = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])

    def rotate(columns, frames):
        hips = columns["Hips"]
        position = [hips["Xposition"], hips["Yposition"], hips["Zposition"]]
        frames[:, position] = frames[:, position] @ turn.T
        frames[:, hips["Zrotation"]] += 40.0

    b = edited(tmp_path, "turned.bvh", rotate)
    times = compare.comparison_times(bvh_a, 0, b, 0, fps=5)
    assert compare.compare(bvh_a, 0, b, 0, times).max_error > 10
    assert compare.compare(bvh_a, 0, b, 0, times, "root").max_error > 5
    assert compare.compare(bvh_a, 0, b, 0, times, "rigid").max_error < 1e-4


def test_renamed_joints_with_mixamo_prefixes_match(bvh_a, tmp_path):
    from game.io.load import load_model
    with open(BVH) as handle:
        lines = handle.read().splitlines()
    renamed = [line.replace("JOINT ", "JOINT mixamorig:").replace("ROOT ", "ROOT mixamorig:")
               for line in lines]
    path = tmp_path / "mixamo.bvh"
    path.write_text("\n".join(renamed) + "\n")
    b = load_model(str(path))
    matching = compare.match_joints(bvh_a, b)
    assert matching.count == 38 and matching.unmatched_a == matching.unmatched_b == []
    assert ["Hips", "mixamorig:Hips"] in matching.pairs()
    assert ["EndSite_LeftToeBase", "EndSite_mixamorig:LeftToeBase"] in matching.pairs()
    assert compare.compare(bvh_a, 0, b, 0, [0.0, 3.0]).max_error == 0.0


def test_report_json_fields(bvh_a, tmp_path):
    def turn_toe(columns, frames):
        frames[10, columns["LeftToeBase"]["Xrotation"]] += 30.0

    b = edited(tmp_path, "toe.bvh", turn_toe)
    report = compare.compare(bvh_a, 0, b, 0, [0.0, 10 * compare.frame_step(bvh_a, 0)], "root")
    data = compare.report_json(report)
    assert set(data) == {"a", "b", "clip_a", "clip_b", "align", "align_root", "times", "matched",
                         "unmatched_a", "unmatched_b", "max_error", "max_error_relative", "max_time",
                         "max_joint", "median_error", "median_error_relative", "skeleton_size",
                         "per_time_max", "per_joint_max"}
    assert data["a"] == "01_01.bvh" and data["b"] == "toe.bvh"
    assert (data["clip_a"], data["clip_b"], data["align"]) == ("Motion", "Motion", "root")
    assert data["align_root"] == ["Hips", "Hips"]
    assert len(data["matched"]) == 38 and data["matched"][0] == ["Hips", "Hips"]
    assert data["max_joint"] == "EndSite_LeftToeBase" and data["max_time"] == data["times"][1]
    assert data["max_error_relative"] == pytest.approx(data["max_error"] / data["skeleton_size"])
    assert data["per_time_max"][0] == 0.0 and data["per_time_max"][1] == data["max_error"]
    assert list(data["per_joint_max"]) == [a for a, _ in data["matched"]]
    assert data["per_joint_max"]["EndSite_LeftToeBase"] == data["max_error"]
    assert data["median_error"] == 0.0 and data["median_error_relative"] == 0.0


def test_relative_values_are_none_for_a_zero_size():
    point = builders.model(builders.skeleton([-1], [[0.0, 0, 0]], names=["Hips"]))
    data = compare.report_json(compare.compare(point, -1, point, -1))
    assert data["skeleton_size"] == 0.0 and data["max_error"] == 0.0
    assert data["max_error_relative"] is None and data["median_error_relative"] is None
    assert data["clip_a"] is None and data["times"] == [0.0] and data["align_root"] is None

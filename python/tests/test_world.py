"""The simulator from Python: senses, actions and the oracle's geometry."""

import numpy as np

import within_reach
from within_reach import oracle


def test_senses_and_limits():
    w = within_reach.World()
    assert w.arm_angles.shape == (7,) and w.arm_angles.dtype == np.float32
    assert w.head_angles.shape == (3,)
    assert w.arm_limits.shape == (7, 2) and (w.arm_limits[:, 0] < w.arm_limits[:, 1]).all()
    width, height = w.image_size
    left, right = w.cameras()
    assert left.shape == (height, width) and left.dtype == np.uint8
    w.colour_cameras = True
    left, _ = w.cameras()
    assert left.shape == (height, width, 3)


def test_a_step_into_the_table_is_refused_and_the_arm_stays():
    w = within_reach.World()
    rng = np.random.default_rng(0)
    refused = 0
    for _ in range(300):
        before = w.arm_angles
        out = w.step_arm(rng.uniform(-0.1, 0.1, 7))
        if out["blocked"]:
            refused += 1
            assert np.array_equal(w.arm_angles, before)
        else:
            assert (np.abs(w.arm_angles - before) <= w.max_arm_delta + 1e-6).all()
        lo, hi = w.arm_limits[:, 0], w.arm_limits[:, 1]
        assert ((w.arm_angles >= lo - 1e-6) & (w.arm_angles <= hi + 1e-6)).all()
    assert refused > 0


def test_objects_and_the_oracle():
    w = within_reach.World()
    assert not w.has_object and oracle.object_centre(w) is None
    w.place_object("sphere", "red", [0.03, 0.03, 0.03], 0.1, 0.8)
    assert w.has_object
    c = oracle.object_centre(w)
    assert np.allclose(c[:2], [0.1, 0.8])
    q = oracle.fixation_angles(w, c)
    w.set_head(q)
    uv = oracle.project(w, "left", c)
    width, height = w.image_size
    assert np.allclose(uv, [width / 2, height / 2], atol=0.5)
    assert oracle.object(w)["shape"] == "sphere"
    copy = w.copy()
    copy.clear_object()
    assert w.has_object and not copy.has_object
    image = oracle.overview(w)
    assert image.ndim == 3 and image.shape[2] == 3


def test_random_objects_are_seeded():
    a, b = within_reach.World(), within_reach.World()
    a.place_random_object(3)
    b.place_random_object(3)
    assert oracle.object(a)["position"].tolist() == oracle.object(b)["position"].tolist()
    b.place_random_object(4, objects="unseen")
    assert oracle.object(a)["position"].tolist() != oracle.object(b)["position"].tolist()


def test_reachability_ground_truth():
    w = within_reach.World()
    reach = oracle.Reachability(w)
    w.place_object("box", "red", [0.03, 0.03, 0.03], 0.0, 1.19)
    far = reach(w)
    w.place_object("box", "red", [0.03, 0.03, 0.03], -0.3, 0.7)
    near = reach(w)
    assert near and not far

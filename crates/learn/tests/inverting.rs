//! Inverting gradients (Hausknecht & Stone 2016): formula, shrinking near a bound, reversal beyond.

use within_reach_learn::{ActionBounds, invert_gradient, invert_gradients};

#[test]
fn formula_on_hand_picked_values() {
    // p in [-1, 3] (width 4), p = 0: toward max the room is 3/4, toward min it is 1/4.
    assert_eq!(invert_gradient(2.0, 0.0, -1.0, 3.0), 2.0 * 3.0 / 4.0);
    assert_eq!(invert_gradient(-2.0, 0.0, -1.0, 3.0), -2.0 * 1.0 / 4.0);
    // g = 0 stays 0.
    assert_eq!(invert_gradient(0.0, 0.5, -1.0, 3.0), 0.0);
    // At the centre both directions are halved.
    assert_eq!(invert_gradient(1.0, 1.0, -1.0, 3.0), 0.5);
    assert_eq!(invert_gradient(-1.0, 1.0, -1.0, 3.0), -0.5);
}

#[test]
fn shrinks_to_zero_at_the_bound_it_points_at() {
    let (lo, hi) = (-0.5, 0.5);
    let mut last = f32::INFINITY;
    for p in [0.0, 0.25, 0.4, 0.49, 0.5] {
        let g = invert_gradient(1.0, p, lo, hi);
        assert!(g >= 0.0 && g < last, "p={p}: {g} should shrink (last {last})");
        last = g;
    }
    assert_eq!(invert_gradient(1.0, hi, lo, hi), 0.0);
    assert_eq!(invert_gradient(-1.0, lo, lo, hi), 0.0);
    // Pointing away from the near bound keeps (almost) the whole gradient.
    assert!((invert_gradient(-1.0, 0.49, lo, hi) + 0.99).abs() < 1e-6);
}

#[test]
fn reverses_sign_beyond_the_bound() {
    let (lo, hi) = (-1.0, 1.0);
    // Above max with an upward gradient: pushed down.
    assert!(invert_gradient(1.0, 1.5, lo, hi) < 0.0);
    assert_eq!(invert_gradient(1.0, 1.5, lo, hi), 1.0 * (1.0 - 1.5) / 2.0);
    // Below min with a downward gradient: pushed up.
    assert!(invert_gradient(-1.0, -1.5, lo, hi) > 0.0);
    // Beyond a bound, a gradient pointing back inside is amplified, not reversed.
    assert!(invert_gradient(-1.0, 1.5, lo, hi) < -1.0);
}

#[test]
fn batch_version_uses_each_components_own_bounds() {
    let bounds = ActionBounds {
        min: vec![0.0, -10.0],
        max: vec![1.0, 10.0],
    };
    let a = [0.75, 5.0, 0.25, -5.0];
    let mut g = [1.0, 1.0, -1.0, -1.0];
    invert_gradients(&mut g, &a, &bounds);
    assert_eq!(g, [0.25, 0.25, -0.25, -0.25]);
}

//! Soft target update, exact on known values.

use within_reach_learn::soft_update;

#[test]
fn exact_on_known_values() {
    let mut target = vec![1.0f32, -2.0, 0.0, 4.0];
    let online = vec![3.0f32, 2.0, 1.0, 4.0];
    soft_update(&mut target, &online, 0.25);
    // 0.25 * online + 0.75 * target, exact in binary floating point for these values.
    assert_eq!(target, vec![1.5, -1.0, 0.25, 4.0]);
    soft_update(&mut target, &online, 1.0);
    assert_eq!(target, online);
}

#[test]
fn converges_geometrically() {
    let mut target = vec![0.0f32];
    for _ in 0..10 {
        soft_update(&mut target, &[1.0], 0.5);
    }
    assert!((target[0] - (1.0 - 0.5f32.powi(10))).abs() < 1e-7);
}

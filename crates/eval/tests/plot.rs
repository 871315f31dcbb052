//! Figures: files that parse, the interval formula, the convex hull's invariants.
use rand::{Rng, SeedableRng};
use within_reach_eval::plot::{
    HeatMap, LinePlot, Region, Series, convex_hull, mean_ci95, write_heat_map, write_line_plot,
};

#[test]
fn mean_ci95_is_the_papers_formula() {
    let (m, h) = mean_ci95(&[0.90, 0.95, 1.0]);
    assert!((m - 0.95).abs() < 1e-12);
    // sample sd 0.05, n 3
    assert!((h - 1.96 * 0.05 / 3f64.sqrt()).abs() < 1e-12);
    assert_eq!(mean_ci95(&[0.7]), (0.7, 0.0));
}

#[test]
fn convex_hull_contains_every_point_and_is_convex() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for _ in 0..50 {
        let n = rng.random_range(3..200);
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|_| (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
            .collect();
        let hull = convex_hull(&pts);
        assert!(hull.len() >= 3);
        let m = hull.len();
        for k in 0..m {
            let (a, b) = (hull[k], hull[(k + 1) % m]);
            assert!(pts.contains(&a), "hull vertices are input points");
            for p in &pts {
                let cross = (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
                assert!(cross >= -1e-12, "point {p:?} outside edge {a:?}-{b:?}");
            }
        }
    }
}

#[test]
fn figures_are_written_as_png_and_svg() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let x: Vec<f64> = (0..50).map(|i| i as f64 * 100.0).collect();
    let y: Vec<f64> = x.iter().map(|v| 1.0 - (-v / 1500.0).exp()).collect();
    let lo = y.iter().map(|v| v - 0.05).collect();
    let hi = y.iter().map(|v| v + 0.05).collect();
    let plot = LinePlot {
        title: "reaching performance",
        x_label: "episode",
        y_label: "share touched",
        series: vec![Series {
            label: "mean, 95% interval".into(),
            x,
            y,
            band: Some((lo, hi)),
        }],
        y_range: Some((0.0, 1.0)),
    };
    let stem = dir.path().join("fig4");
    write_line_plot(&stem, &plot).expect("written");
    let png = std::fs::read(stem.with_extension("png")).expect("png");
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(stem.with_extension("svg")).expect("svg");
    assert!(svg.contains("<svg") && svg.contains("reaching performance"));

    let (nx, ny) = (16, 8);
    let values: Vec<f64> = (0..nx * ny).map(|k| (k % nx) as f64 / nx as f64).collect();
    let region: Vec<bool> = (0..nx * ny).map(|k| k % nx < 6).collect();
    let map = HeatMap {
        title: "reachability",
        x_range: (-0.8, 0.8),
        y_range: (0.4, 1.2),
        nx,
        ny,
        values,
        regions: vec![Region::truth(region, "ground-truth border")],
        polygon: Some(vec![(-0.7, 0.5), (-0.2, 0.5), (-0.4, 0.9)]),
        value_label: "P(reachable)",
    };
    let stem = dir.path().join("fig5");
    write_heat_map(&stem, &map).expect("written");
    assert_eq!(&std::fs::read(stem.with_extension("png")).expect("png")[1..4], b"PNG");
    assert!(
        std::fs::read_to_string(stem.with_extension("svg"))
            .expect("svg")
            .contains("reachability")
    );
    // no temporary files are left behind
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

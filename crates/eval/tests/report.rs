//! `within-reach report`: each run's figures over its last 10% and, with `--from-episode`, over
//! its episodes from there on; a span past a run's end is refused before anything is written.
use std::path::Path;
use within_reach_eval::summary::report;

/// A stage-3 `metrics.csv` of `n` episodes, all reachable, touched from episode `touched_from`
/// on, with Re_alpha predicting `predicted` throughout.
fn write_run(dir: &Path, n: usize, touched_from: usize, predicted: f64) {
    let mut csv = String::from("episode,steps,success,reachable,predicted\n");
    for i in 0..n {
        csv += &format!("{i},10,{},1,{predicted}\n", (i >= touched_from) as u8);
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("metrics.csv"), csv).unwrap();
}

#[test]
fn report_gives_the_last_tenth_and_a_span_from_an_episode() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    write_run(&a, 40, 20, 0.9); // P > 1/2 on reachable placements: no prediction error
    write_run(&b, 40, 30, 0.2); // every prediction wrong
    let out = tmp.path().join("out");
    let f = report(&[a.clone(), b.clone()], &out, Some(10)).unwrap();
    assert_eq!(f.len(), 2);
    // last 10%: episodes 36-39, all touched
    assert_eq!(f[0].last10.reaching_performance, 1.0);
    assert_eq!(f[0].last10.prediction_error, 0.0);
    assert_eq!(f[1].last10.prediction_error, 1.0);
    // from episode 10: 30 episodes, 20 of them touched in a, 10 in b
    let (fa, fb) = (f[0].from.unwrap(), f[1].from.unwrap());
    assert_eq!((fa.reachable, fb.reachable), (30, 30));
    assert!((fa.reaching_performance - 20.0 / 30.0).abs() < 1e-12);
    assert!((fb.reaching_performance - 10.0 / 30.0).abs() < 1e-12);
    assert!(out.join("fig4.png").exists() && out.join("fig4.csv").exists());
    // without the option, no span
    assert!(report(std::slice::from_ref(&a), &out, None).unwrap()[0].from.is_none());
    // a span past a run's last episode names the run and writes nothing
    let out2 = tmp.path().join("out2");
    let e = report(&[a, b.clone()], &out2, Some(40)).unwrap_err().to_string();
    assert!(e.contains("--from-episode 40") && e.contains("40 episodes"), "{e}");
    assert!(!out2.exists(), "nothing written");
}

#[test]
fn the_out_of_reach_cells_of_a_fig5_csv_and_the_distance_to_them() {
    use within_reach_eval::reach::{nearest_distance, read_out_of_reach_cells};
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("fig5.csv");
    std::fs::write(
        &path,
        "x,y,probability,reachable\n-0.775,0.425,0.0052,1\n-0.725,0.425,0.9807,0\n-0.675,0.475,0.5,0\n",
    )
    .unwrap();
    let cells = read_out_of_reach_cells(&path).unwrap();
    assert_eq!(cells, vec![(-0.725, 0.425), (-0.675, 0.475)]);
    // the reachable cell's centre is one 5 cm cell from the nearest out-of-reach one
    assert!((nearest_distance(&cells, (-0.775, 0.425)) - 0.05).abs() < 1e-9);
    assert_eq!(nearest_distance(&[], (0.0, 0.0)), f64::INFINITY);
    // a file without the column is an error naming it
    std::fs::write(&path, "x,y,probability\n0,0,1\n").unwrap();
    let e = read_out_of_reach_cells(&path).unwrap_err().to_string();
    assert!(e.contains("reachable") && e.contains("fig5.csv"), "{e}");
}

/// A `summary.json` as `within-reach eval` writes it, with the figures the means are taken of.
fn summary(reaching: f64, without_noise: Option<f64>, iou: f64) -> within_reach_eval::summary::Summary {
    let mut v = serde_json::json!({
        "fixation_success_seen": 1.0, "fixation_success_unseen": 0.99, "fixation_median_px_unseen": 0.5,
        "f_eta_median_deg": 1.7, "f_eta_p90_deg": 3.0, "f_eta_outside_median_deg": 4.0,
        "hand_fixation_success": 0.98, "hand_eye_pairs": 400,
        "reaching_performance": reaching, "reachability_prediction_error": 0.02,
        "reachability_map_iou": iou, "reachability_map_error": 0.03,
        "episodes": 8000, "episodes_per_stage": [3000, 2000, 8000],
        "train_wall_s": [1.0, 2.0, 3.0], "eval_wall_s": 1.0, "wall_s": 7.0
    });
    if let Some(g) = without_noise {
        v["reaching_without_noise"] = g.into();
        v["reachable_without_noise"] = 305.into();
    }
    serde_json::from_value(v).unwrap()
}

#[test]
fn the_means_of_several_evaluations_and_their_95_percent_intervals() {
    use within_reach_eval::summary::summary_means;
    let runs = [
        summary(0.96, Some(0.90), 0.94),
        summary(0.98, None, 0.96),
        summary(0.97, Some(0.94), 0.95),
    ];
    let m = summary_means(&runs);
    assert_eq!(m.runs, 3);
    let (mean, half) = m.reaching_performance;
    // sample sd of 0.96, 0.98, 0.97 is 0.01: 1.96 * 0.01 / sqrt(3)
    assert!((mean - 0.97).abs() < 1e-12 && (half - 1.96 * 0.01 / 3f64.sqrt()).abs() < 1e-12);
    // the figure without noise over the two runs that have it (0.90, 0.94: sd 0.02 sqrt 2)
    assert_eq!(m.runs_without_noise, 2);
    let (g, gh) = m.reaching_without_noise.unwrap();
    assert!((g - 0.92).abs() < 1e-12 && (gh - 1.96 * 0.02).abs() < 1e-9);
    assert!((m.reachability_map_iou.0 - 0.95).abs() < 1e-12);
    // one run: its figures, no interval; no run with the figure: none
    let one = summary_means(&runs[1..2]);
    assert_eq!(one.reaching_performance, (0.98, 0.0));
    assert!(one.reaching_without_noise.is_none() && one.runs_without_noise == 0);
}

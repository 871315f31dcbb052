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

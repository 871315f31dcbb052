//! `within-reach report`: several runs' stage-3 metrics in one Fig. 4 with 95% intervals.

use std::path::{Path, PathBuf};

use anyhow::Result;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run directories (`within-reach run --out ...`) or stage-3 directories.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Where to write fig4.png/.svg/.csv (created if missing); for a sweep, its own directory by
    /// default.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also the figures over each run's episodes from this one on (0-based): many more
    /// placements than the last 10%, for comparing settings once learning has levelled off.
    #[arg(long)]
    from_episode: Option<usize>,
}

pub fn run(args: Args) -> Result<()> {
    if let [dir] = args.runs.as_slice()
        && dir.join(within_reach_run::sweep::SWEEP_FILE).exists()
    {
        return sweep_report(dir, args.out.as_deref().unwrap_or(dir));
    }
    let out = args.out.as_deref().ok_or_else(|| {
        anyhow::anyhow!("--out: where to write the merged Fig. 4 (only a sweep's report has a default)")
    })?;
    report(&args.runs, out, args.from_episode)
}

/// A sweep's report: one line per group, each figure as mean +- 95% half-width over its finished
/// runs; Fig. 4 per group and the groups side by side.
fn sweep_report(dir: &Path, out: &Path) -> Result<()> {
    let (sweep, _) = within_reach_run::sweep::load(dir)?;
    let groups = sweep.groups(dir);
    let table = within_reach_eval::summary::sweep_report(out, &groups)?;
    let f = |(m, h): (f64, f64), scale: f64| format!("{:.1} +- {:.1}", scale * m, scale * h);
    println!(
        "{:<40} {:>6} {:>15} {:>15} {:>15} {:>13} {:>15} {:>13}",
        "group", "runs", "reaching %", "no noise %", "pred. error %", "IoU", "fixation %", "f_eta deg"
    );
    for g in &table {
        println!(
            "{:<40} {:>6} {:>15} {:>15} {:>15} {:>13} {:>15} {:>13}",
            g.group,
            format!("{}/{}", g.means.runs, g.planned),
            f(g.means.reaching_performance, 100.0),
            g.means.reaching_without_noise.map_or("-".to_string(), |x| f(x, 100.0)),
            f(g.means.reachability_prediction_error, 100.0),
            f(g.means.reachability_map_iou, 1.0),
            f(g.means.fixation_success_unseen, 100.0),
            f(g.means.f_eta_median_deg, 1.0)
        );
    }
    println!(
        "(mean +- 1.96 sigma / sqrt(K) over each group's finished runs, reaching and prediction error over the last \
         10% of episodes) wrote report.csv, fig4-groups.png/.svg and <group>/fig4.* in {}",
        out.display()
    );
    Ok(())
}

/// Writes the merged Fig. 4 of `runs` into `out` and prints each run's figures and their mean.
pub fn report(runs: &[PathBuf], out: &Path, from_episode: Option<usize>) -> Result<()> {
    let figures = within_reach_eval::summary::report(runs, out, from_episode)?;
    let pct = |v: f64| 100.0 * v;
    let mut header = format!(
        "{:<40} {:>20} {:>17}",
        "run", "reaching performance", "prediction error"
    );
    if let Some(k) = from_episode {
        header += &format!("   from episode {k}: {:>9} {:>10}", "reaching", "pred. err");
    }
    println!("{header}   (first two: last 10% of episodes)");
    for f in &figures {
        let mut line = format!(
            "{:<40} {:>19.1}% {:>16.1}%",
            f.dir.display(),
            pct(f.last10.reaching_performance),
            pct(f.last10.prediction_error)
        );
        if let Some(g) = &f.from {
            line += &format!(
                "   {:>16}{:>9.1}% {:>9.1}%",
                "",
                pct(g.reaching_performance),
                pct(g.prediction_error)
            );
        }
        println!("{line}");
    }
    let ci = |v: Vec<f64>| within_reach_eval::plot::mean_ci95(&v);
    let (pm, ph) = ci(figures.iter().map(|f| pct(f.last10.reaching_performance)).collect());
    let (em, eh) = ci(figures.iter().map(|f| pct(f.last10.prediction_error)).collect());
    let mut line = format!(
        "{:<40} {pm:>12.1} +- {ph:.1}% {em:>9.1} +- {eh:.1}%",
        format!("mean and 95% interval ({})", runs_of(figures.len()))
    );
    if from_episode.is_some() {
        let from: Vec<_> = figures.iter().filter_map(|f| f.from).collect();
        let (qm, qh) = ci(from.iter().map(|g| pct(g.reaching_performance)).collect());
        let (rm, rh) = ci(from.iter().map(|g| pct(g.prediction_error)).collect());
        line += &format!("   {:>9}{qm:>7.1} +- {qh:.1}% {rm:>5.1} +- {rh:.1}%", "");
    }
    println!("{line}");
    let missed: Vec<String> = figures
        .iter()
        .map(|f| format!("{} of {}", f.all.touched_unreachable, f.all.labelled - f.all.reachable))
        .collect();
    println!(
        "touched though the ground truth calls them out of reach (witnesses its searches missed), all episodes: {}",
        missed.join(", ")
    );
    print_evaluations(&figures);
    println!("wrote fig4.png/.svg/.csv in {}", out.display());
    Ok(())
}

/// The runs' evaluations (`summary.json`), one line each, for the runs that have one: the
/// README's table per body.
fn print_evaluations(figures: &[within_reach_eval::summary::RunFigures]) {
    let rows: Vec<_> = figures
        .iter()
        .filter_map(|f| f.summary.as_ref().map(|s| (&f.dir, s)))
        .collect();
    if rows.is_empty() {
        return;
    }
    println!(
        "\n{:<40} {:>10} {:>9} {:>6} {:>10} {:>9} {:>9} {:>6} {:>9} {:>8}",
        "evaluation (summary.json)",
        "fixation",
        "f_eta",
        "pairs",
        "hand fix.",
        "reaching",
        "no noise",
        "IoU",
        "IoU seen",
        "wall"
    );
    for &(dir, s) in &rows {
        let seen = s
            .reachability_map_iou_seen_objects
            .map_or("-".to_string(), |v| format!("{v:.2}"));
        let greedy = s
            .reaching_without_noise
            .map_or("-".to_string(), |v| format!("{:.1}%", 100.0 * v));
        println!(
            "{:<40} {:>9.1}% {:>5.2} deg {:>6} {:>9.0}% {:>8.1}% {:>9} {:>6.2} {:>9} {:>7.0}s",
            dir.display(),
            100.0 * s.fixation_success_unseen,
            s.f_eta_median_deg,
            s.hand_eye_pairs,
            100.0 * s.hand_fixation_success,
            100.0 * s.reaching_performance,
            greedy,
            s.reachability_map_iou,
            seen,
            s.train_wall_s.iter().sum::<f64>()
        );
    }
    if rows.len() > 1 {
        let summaries: Vec<_> = rows.iter().map(|(_, s)| (*s).clone()).collect();
        let m = within_reach_eval::summary::summary_means(&summaries);
        let pm = |(v, h): (f64, f64)| format!("{:.1} +- {:.1}", 100.0 * v, 100.0 * h);
        println!(
            "{}: fixation {}%, f_eta {:.2} +- {:.2} deg, reaching {}%, no noise {}, IoU {:.2} +- {:.2}",
            format_args!("mean and 95% interval ({})", runs_of(m.runs)),
            pm(m.fixation_success_unseen),
            m.f_eta_median_deg.0,
            m.f_eta_median_deg.1,
            pm(m.reaching_performance),
            without_noise_cell(&m),
            m.reachability_map_iou.0,
            m.reachability_map_iou.1
        );
    }
    println!(
        "(fixation of unseen objects; f_eta's median error; the hand-fixation policy's success; reaching: the last \
         10% with noise, no noise: the policy without it; wall: training)"
    );
}

/// "1 run", "5 runs".
fn runs_of(n: usize) -> String {
    if n == 1 {
        "1 run".to_string()
    } else {
        format!("{n} runs")
    }
}

/// The mean line's figure without noise: "94.4 +- 2.6%", "... (4 runs)" when only some runs
/// have it, "-" when none has.
fn without_noise_cell(m: &within_reach_eval::summary::SummaryMeans) -> String {
    match m.reaching_without_noise {
        None => "-".to_string(),
        Some((v, h)) if m.runs_without_noise < m.runs => {
            format!(
                "{:.1} +- {:.1}% ({})",
                100.0 * v,
                100.0 * h,
                runs_of(m.runs_without_noise)
            )
        }
        Some((v, h)) => format!("{:.1} +- {:.1}%", 100.0 * v, 100.0 * h),
    }
}

#[cfg(test)]
mod tests {
    use super::without_noise_cell;
    use within_reach_eval::summary::SummaryMeans;

    #[test]
    fn the_cell_without_noise_says_over_how_many_runs() {
        let mut m = SummaryMeans {
            runs: 5,
            reaching_performance: (0.97, 0.01),
            reaching_without_noise: Some((0.944, 0.026)),
            runs_without_noise: 5,
            reachability_prediction_error: (0.01, 0.0),
            reachability_map_iou: (0.95, 0.01),
            fixation_success_unseen: (0.99, 0.0),
            f_eta_median_deg: (1.7, 0.1),
        };
        assert_eq!(without_noise_cell(&m), "94.4 +- 2.6%");
        m.runs_without_noise = 4;
        assert_eq!(without_noise_cell(&m), "94.4 +- 2.6% (4 runs)");
        m.runs_without_noise = 1;
        assert_eq!(without_noise_cell(&m), "94.4 +- 2.6% (1 run)");
        m.reaching_without_noise = None;
        m.runs_without_noise = 0;
        assert_eq!(without_noise_cell(&m), "-");
    }
}

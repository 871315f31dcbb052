//! `within-reach report`: several runs' stage-3 metrics in one Fig. 4 with 95% intervals.

use std::path::{Path, PathBuf};

use anyhow::Result;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run directories (`within-reach run --out ...`) or stage-3 directories.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Where to write fig4.png/.svg/.csv (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Also the figures over each run's episodes from this one on (0-based): many more
    /// placements than the last 10%, for comparing settings once learning has levelled off.
    #[arg(long)]
    from_episode: Option<usize>,
}

pub fn run(args: Args) -> Result<()> {
    report(&args.runs, &args.out, args.from_episode)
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
        format!("mean and 95% interval ({} runs)", figures.len())
    );
    if from_episode.is_some() {
        let from: Vec<_> = figures.iter().filter_map(|f| f.from).collect();
        let (qm, qh) = ci(from.iter().map(|g| pct(g.reaching_performance)).collect());
        let (rm, rh) = ci(from.iter().map(|g| pct(g.prediction_error)).collect());
        line += &format!("   {:>9}{qm:>7.1} +- {qh:.1}% {rm:>5.1} +- {rh:.1}%", "");
    }
    println!("{line}");
    println!("wrote fig4.png/.svg/.csv in {}", out.display());
    Ok(())
}

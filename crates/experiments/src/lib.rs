//! The experiments are the `examples/` of this crate; see its README. This library holds what
//! they share: [`Fig5Cell`] and [`map_iou`], for the programs that read a run's `fig5.csv`, and
//! [`Args`], a small command-line reader (no dependency), so that every experiment takes its
//! options as arguments in one way:
//!
//! - positional arguments, in the order the experiment's header lists them;
//! - `--name VALUE` or `--name=VALUE` options;
//! - `--name` switches (named when the arguments are read, so that `--name` never takes a value);
//! - `--help`, which prints the experiment's usage.
//!
//! Anything else on the command line (an unknown option, a positional argument too many, a value
//! that does not parse) stops the program with its usage and exit code 2.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::fmt::Display;
use std::str::FromStr;

/// One cell of a run's `fig5.csv`: its centre (x, y, metres), Re_alpha's probability there and
/// the evaluation's truth for Fig. 5's cube.
#[derive(Debug, Clone, Copy)]
pub struct Fig5Cell {
    pub x: f32,
    pub y: f32,
    pub probability: f32,
    pub reachable: bool,
}

/// The cells of `RUN_DIR/fig5.csv` (`x,y,probability,reachable,...`), row by row; panics with the
/// file's name when it is missing or malformed (a design-time program's input).
pub fn read_fig5(run_dir: &std::path::Path) -> Vec<Fig5Cell> {
    let path = run_dir.join("fig5.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let num = |i: usize| -> f32 {
                v.get(i)
                    .and_then(|s| s.parse().ok())
                    .unwrap_or_else(|| panic!("{}: bad line {l:?}", path.display()))
            };
            Fig5Cell {
                x: num(0),
                y: num(1),
                probability: num(2),
                reachable: v.get(3) == Some(&"1"),
            }
        })
        .collect()
}

/// The IoU of the predicted cells (P > 1/2) and those `truth` calls reachable, with the counts
/// of predicted-but-not-true and true-but-not-predicted cells.
pub fn map_iou(cells: &[Fig5Cell], truth: &dyn Fn(usize) -> bool) -> (f64, usize, usize) {
    let (mut inter, mut union, mut fp, mut fn_) = (0, 0, 0, 0);
    for (i, c) in cells.iter().enumerate() {
        let (p, t) = (c.probability > 0.5, truth(i));
        inter += (p && t) as usize;
        union += (p || t) as usize;
        fp += (p && !t) as usize;
        fn_ += (!p && t) as usize;
    }
    (inter as f64 / union.max(1) as f64, fp, fn_)
}

/// The command line of one experiment.
#[derive(Debug)]
pub struct Args {
    usage: &'static str,
    positional: Vec<String>,
    /// (name, value): `None` for a switch.
    options: Vec<(String, Option<String>)>,
    /// The option names read so far.
    read: RefCell<BTreeSet<String>>,
    /// How many positional arguments the experiment reads (the largest index read + 1).
    positional_read: RefCell<usize>,
}

impl Args {
    /// Reads `std::env::args()`. `switches` are the option names that take no value; `usage` is
    /// printed for `--help` and with every error.
    pub fn parse(usage: &'static str, switches: &[&str]) -> Args {
        Args::from_args(usage, switches, std::env::args().skip(1))
    }

    /// As [`Args::parse`], from given arguments (without the program's name).
    pub fn from_args(usage: &'static str, switches: &[&str], args: impl IntoIterator<Item = String>) -> Args {
        let mut positional = Vec::new();
        let mut options = Vec::new();
        let mut it = args.into_iter();
        let mut only_positional = false;
        while let Some(a) = it.next() {
            if only_positional {
                positional.push(a);
                continue;
            }
            if a == "--" {
                only_positional = true;
            } else if a == "--help" || a == "-h" {
                println!("{usage}");
                std::process::exit(0);
            } else if let Some(name) = a.strip_prefix("--") {
                if let Some((name, value)) = name.split_once('=') {
                    options.push((name.to_string(), Some(value.to_string())));
                } else if switches.contains(&name) {
                    options.push((name.to_string(), None));
                } else {
                    match it.next() {
                        Some(value) => options.push((name.to_string(), Some(value))),
                        None => fail(usage, format!("--{name}: expected a value after it")),
                    }
                }
            } else {
                positional.push(a);
            }
        }
        Args {
            usage,
            positional,
            options,
            read: RefCell::new(BTreeSet::new()),
            positional_read: RefCell::new(0),
        }
    }

    /// Stops the program with `message` and the usage (exit code 2).
    pub fn fail(&self, message: impl Display) -> ! {
        fail(self.usage, message)
    }

    fn mark(&self, name: &str) {
        self.read.borrow_mut().insert(name.to_string());
    }

    fn parse_value<T: FromStr>(&self, what: &str, v: &str) -> T
    where
        T::Err: Display,
    {
        v.parse().unwrap_or_else(|e| self.fail(format!("{what} = {v:?}: {e}")))
    }

    /// Positional argument `index` (0 for the first after the program's name), if given.
    pub fn positional<T: FromStr>(&self, index: usize, name: &str) -> Option<T>
    where
        T::Err: Display,
    {
        let mut n = self.positional_read.borrow_mut();
        *n = (*n).max(index + 1);
        self.positional.get(index).map(|v| self.parse_value(name, v))
    }

    /// Positional argument `index`, or `default`.
    pub fn positional_or<T: FromStr>(&self, index: usize, name: &str, default: T) -> T
    where
        T::Err: Display,
    {
        self.positional(index, name).unwrap_or(default)
    }

    /// Positional argument `index`; its absence stops the program with the usage.
    pub fn required<T: FromStr>(&self, index: usize, name: &str) -> T
    where
        T::Err: Display,
    {
        self.positional(index, name)
            .unwrap_or_else(|| self.fail(format!("{name}: missing")))
    }

    /// The positional arguments from `index` on (all of them are the experiment's).
    pub fn rest(&self, index: usize) -> Vec<String> {
        *self.positional_read.borrow_mut() = usize::MAX;
        self.positional.iter().skip(index).cloned().collect()
    }

    /// Option `--name VALUE`, if given (the last one wins).
    pub fn option<T: FromStr>(&self, name: &str) -> Option<T>
    where
        T::Err: Display,
    {
        self.mark(name);
        let v = self.options.iter().rev().find(|(n, _)| n == name)?;
        match &v.1 {
            Some(v) => Some(self.parse_value(&format!("--{name}"), v)),
            None => self.fail(format!("--{name}: expected a value")),
        }
    }

    /// Option `--name VALUE`, or `default`.
    pub fn option_or<T: FromStr>(&self, name: &str, default: T) -> T
    where
        T::Err: Display,
    {
        self.option(name).unwrap_or(default)
    }

    /// Option `--name A,B,C`: a comma-separated list, if given.
    pub fn list<T: FromStr>(&self, name: &str) -> Option<Vec<T>>
    where
        T::Err: Display,
    {
        let s: String = self.option(name)?;
        Some(
            s.split(',')
                .map(|v| self.parse_value(&format!("--{name}"), v.trim()))
                .collect(),
        )
    }

    /// Switch `--name` (a name given to [`Args::parse`] as a switch).
    pub fn switch(&self, name: &str) -> bool {
        self.mark(name);
        self.options.iter().any(|(n, v)| n == name && v.is_none())
    }

    /// The world of `--robot DIR` (a robot folder, as the CLI's `--robot` reads it), else of the
    /// built-in robot, with the default simulator settings; a folder that does not read stops
    /// the program with the loader's error.
    pub fn world(&self) -> within_reach_sim::World {
        use within_reach_sim::{RobotFiles, SimConfig, World};
        let files = match self.option::<std::path::PathBuf>("robot") {
            Some(dir) => {
                RobotFiles::load(&dir, None).unwrap_or_else(|e| self.fail(format!("--robot {}: {e}", dir.display())))
            }
            None => RobotFiles::builtin(),
        };
        World::from_robot(files, SimConfig::default()).unwrap_or_else(|e| self.fail(format!("robot: {e}")))
    }

    /// Checks, once every argument has been read, that nothing else was given: an option the
    /// experiment does not know, or more positional arguments than it reads, stops the program.
    pub fn finish(&self) {
        let read = self.read.borrow();
        if let Some((name, _)) = self.options.iter().find(|(n, _)| !read.contains(n)) {
            self.fail(format!("--{name}: no such option"));
        }
        let n = *self.positional_read.borrow();
        if self.positional.len() > n {
            self.fail(format!("{:?}: unexpected argument", self.positional[n]));
        }
    }
}

fn fail(usage: &str, message: impl Display) -> ! {
    eprintln!("error: {message}\n\n{usage}");
    std::process::exit(2)
}

#[cfg(test)]
mod tests {
    use super::Args;

    fn args(v: &[&str]) -> Args {
        Args::from_args("usage", &["wide"], v.iter().map(|s| s.to_string()))
    }

    #[test]
    fn reads_positional_options_and_switches() {
        let a = args(&["2000", "--sigmas", "4", "--wide", "6", "--minerr=0.002", "k=v"]);
        assert_eq!(a.positional_or(0, "views", 3000), 2000);
        assert_eq!(a.positional_or(1, "epochs", 1), 6);
        assert_eq!(a.rest(2), vec!["k=v".to_string()]);
        assert_eq!(a.option::<f32>("sigmas"), Some(4.0));
        assert_eq!(a.option::<f32>("minerr"), Some(0.002));
        assert_eq!(a.option::<f32>("erode"), None);
        assert!(a.switch("wide"));
        assert!(!a.switch("ae"));
        a.finish();
    }

    #[test]
    fn lists_split_on_commas() {
        let a = args(&["--angles", "-1.1, 0.3"]);
        assert_eq!(a.list::<f32>("angles"), Some(vec![-1.1, 0.3]));
    }
}

//! The project speaks of itself only: no tracked file names how the work was organised (its
//! sittings, numbered issues, the people who planned it), a temporary-directory path, or speaks
//! in the first person. Dates, commits and EXPERIMENTS.md entries say where a finding comes from
//! instead. The words looked for are spelled in pieces here, so that this file passes a plain
//! `git grep` for them too.

/// The words that name the organisation of the work (whole words, any case).
const SITTING: [&str; 2] = [concat!("sess", "ion"), concat!("sess", "ions")];
const PLAN_WORD: &str = concat!("plan", "ner");
const TMP: &str = concat!("/t", "mp/");

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The tracked text files (by `git ls-files`; without git, for example in a source tarball,
/// there is nothing to check).
fn tracked_text_files() -> Vec<PathBuf> {
    let Ok(out) = Command::new("git").arg("ls-files").current_dir(root()).output() else {
        return Vec::new();
    };
    if !out.status.success() {
        return Vec::new();
    }
    String::from_utf8_lossy(&out.stdout)
        .lines()
        // the licences are legal texts
        .filter(|f| !f.starts_with("LICENSE"))
        .map(|f| root().join(f))
        .filter(|p| p.is_file())
        .collect()
}

/// The words of `text`, lower-case, with their positions.
fn words(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split(|c: char| !c.is_alphanumeric() && c != '_')
        .scan(0usize, |pos, w| {
            let at = *pos;
            *pos += w.len() + 1;
            Some((at, w))
        })
        .filter(|(_, w)| !w.is_empty())
}

/// What is wrong with one line of prose (a Markdown line, a comment, a TOML line), if anything.
fn offence(prose: &str) -> Option<String> {
    let lower = prose.to_lowercase();
    if lower.contains(TMP) {
        return Some("a temporary-directory path".into());
    }
    if lower.contains(PLAN_WORD) {
        return Some(format!("`{PLAN_WORD}`"));
    }
    let ws: Vec<(usize, &str)> = words(&lower).collect();
    if let Some((_, w)) = ws.iter().find(|(_, w)| SITTING.contains(w)) {
        return Some(format!("a history label (`{w}`)"));
    }
    for pair in ws.windows(2) {
        let (a, b) = (pair[0].1, pair[1].1);
        let numbered = b.chars().next().is_some_and(|c| c.is_ascii_digit());
        if numbered && matches!(a, "issue" | "issues") {
            return Some(format!("a history label (`{a} {b}`)"));
        }
    }
    if let Some((_, w)) = ws
        .iter()
        .find(|(_, w)| matches!(*w, "we" | "our" | "ours" | "my" | "mine"))
    {
        return Some(format!("first person (`{w}`)"));
    }
    // the pronoun (a capital i alone), except the paper's table numerals (Tables I-III)
    let cased: Vec<(usize, &str)> = words(prose).collect();
    for (i, (_, w)) in cased.iter().enumerate() {
        let numeral = i > 0 && matches!(cased[i - 1].1, "Table" | "Tables" | "II" | "III")
            || cased.get(i + 1).is_some_and(|(_, n)| matches!(*n, "II" | "III"));
        if *w == "I" && !numeral {
            return Some("first person (`I`)".into());
        }
    }
    None
}

#[test]
fn no_tracked_file_names_the_history_of_the_work_or_speaks_in_the_first_person() {
    let mut found = Vec::new();
    for path in tracked_text_files() {
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue; // not text
        };
        let rust = path.extension().is_some_and(|e| e == "rs");
        for (n, line) in text.lines().enumerate() {
            // in Rust only the comments are prose (identifiers are not words)
            let prose = if rust {
                match line.find("//") {
                    Some(i) => &line[i..],
                    None => continue,
                }
            } else {
                line
            };
            if let Some(why) = offence(prose) {
                let rel = path.strip_prefix(root()).unwrap_or(&path).display().to_string();
                found.push(format!("{rel}:{}: {why}: {}", n + 1, line.trim()));
            }
        }
    }
    assert!(found.is_empty(), "{} lines:\n{}", found.len(), found.join("\n"));
}

#[test]
fn the_check_itself_catches_what_it_must() {
    for bad in [
        format!("Measured in {} 13 on five seeds", SITTING[0]),
        format!("the default is wider since {}", SITTING[0]),
        format!("over three {}", SITTING[1]),
        "see issue 6".to_string(),
        format!("the {PLAN_WORD} decided"),
        format!("written to {TMP}run1"),
        "we read eq. (10) as squared".to_string(),
        "I tried the gemm crate".to_string(),
        concat!("//", " ou", "r choice").to_string(),
    ] {
        assert!(offence(&bad).is_some(), "{bad}");
    }
    for good in [
        "Tables I-III and Table I's gamma",
        "issues are welcome",
        "the mean of the wide spread",
        "a temporary directory",
    ] {
        assert_eq!(offence(good), None, "{good}");
    }
}

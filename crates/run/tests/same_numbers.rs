//! Same seed, same numbers: the tiny preset's whole run (`within-reach run --preset tiny --seed 1`)
//! gives the summary and the final weights recorded in `fixtures/tiny_seed1.json` (before the
//! crates were laid out by role on 2026-12-18, commit 6e61a7d), byte for byte (the weights'
//! content: header and tensors, without the checksum the files carry since). A change that
//! moves code must not move a number; a change that is meant to change the method records the
//! fixture again, and says so.

use std::path::Path;

use sha2::{Digest, Sha256};
use within_reach_eval::summary::Evaluation;
use within_reach_run::pipeline::run_pipeline;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::config::Preset;
use within_reach_stages::run_dir::{PipelineConfig, PipelineRun};

/// A CSV file's SHA-256; a safetensors file's content hash (its checksum without itself).
fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if path.extension().is_some_and(|e| e == "safetensors") {
        return within_reach_learn::checkpoint::content_sha256(&bytes).expect("a safetensors file");
    }
    Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn the_tiny_run_of_seed_1_gives_the_recorded_summary_and_weights() {
    let fixture: serde_json::Value = serde_json::from_str(include_str!("fixtures/tiny_seed1.json")).unwrap();
    let world = World::default_robot(SimConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let run = PipelineRun {
        seed: 1,
        pipeline: PipelineConfig::preset(Preset::Tiny),
    };
    run_pipeline(&dir, &run, &world, &Evaluation::for_preset(Preset::Tiny), &mut |_| {}).unwrap();

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let recorded = fixture["summary"].as_object().unwrap();
    for (key, value) in recorded {
        assert_eq!(&summary[key], value, "summary.json's `{key}`");
    }
    // every figure of the summary is recorded, the wall times apart
    for key in summary.as_object().unwrap().keys() {
        assert!(
            recorded.contains_key(key) || key.contains("wall"),
            "summary.json's `{key}` is not in the fixture: record it"
        );
    }
    for (file, hash) in fixture["sha256"].as_object().unwrap() {
        assert_eq!(&sha256(&dir.join(file)), hash.as_str().unwrap(), "{file}");
    }
}

//! Prints the learn benchmark report as JSON: `cargo run --release --example bench_learn`.
fn main() {
    let opts = within_reach_learn::bench::BenchOptions::default();
    let report = within_reach_learn::bench::run(&opts).expect("benchmark runs");
    println!("{}", serde_json::to_string_pretty(&report).expect("report serialises"));
}

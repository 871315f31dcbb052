//! Time per product of matrixmultiply's `sgemm` and of the fast path's `gemm` (its own AVX-512
//! kernel where the CPU has AVX-512, matrixmultiply elsewhere) on the GEMM shapes of one
//! fast-path DDPG update at the paper's sizes (batch 256; critic 25 -> 250 -> 200 -> 1, actor 18
//! -> 200 -> 150 -> 7) and of one half-batch of stage 1's conv encoder (16 images of 2x32x32;
//! 17, 32, 32 channels, kernels 5, 3, 3, strides 2, 1, 1), each timed over repetitions, the two
//! alternated in one run, and the sums (a profiling aid). Backs BENCHMARKS.md's "GEMM on the
//! update's shapes":
//!
//! `cargo run --release -p within-reach-experiments --example gemm_shapes -- [ITERS]`
//!
//! - `ITERS` (default 1000): timed repetitions per shape and path.
//!
//! Run time on 2 cores: about 20 s at the default (estimate from a 100-iteration run, one thread).
use std::time::Instant;

use within_reach_experiments::Args;
use within_reach_learn::fast::gemm::{gemm, matrixmultiply_gemm};

/// Microseconds per product of matrixmultiply (`fast` false) or the fast path's `gemm`.
#[allow(clippy::too_many_arguments)]
fn time(m: usize, k: usize, n: usize, at: bool, bt: bool, iters: usize, fast: bool) -> f64 {
    let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 13) as f32 / 13.0 - 0.5).collect();
    let b: Vec<f32> = (0..k * n).map(|i| ((i * 104_729) % 11) as f32 / 11.0 - 0.5).collect();
    let mut c = vec![0.0f32; m * n];
    let t = Instant::now();
    for _ in 0..iters {
        if fast {
            gemm(m, k, n, 1.0, &a, at, &b, bt, 0.0, &mut c);
        } else {
            matrixmultiply_gemm(m, k, n, 1.0, &a, at, &b, bt, 0.0, &mut c);
        }
    }
    std::hint::black_box(&c);
    t.elapsed().as_secs_f64() * 1e6 / iters as f64
}

fn main() {
    let args = Args::parse("usage: gemm_shapes [ITERS]", &[]);
    let iters: usize = args.positional_or(0, "ITERS", 1000);
    args.finish();
    if iters == 0 {
        args.fail("ITERS must be positive");
    }
    // (m, k, n, a transposed, b transposed, label)
    let shapes = [
        (256, 18, 200, false, false, "actor fwd l0"),
        (256, 200, 150, false, false, "actor fwd l1"),
        (256, 150, 7, false, false, "actor fwd l2"),
        (256, 25, 250, false, false, "critic fwd l0"),
        (256, 250, 200, false, false, "critic fwd l1"),
        (256, 200, 1, false, false, "critic fwd l2"),
        (200, 256, 1, true, false, "critic dW l2"),
        (256, 1, 200, false, true, "critic dx l2"),
        (250, 256, 200, true, false, "critic dW l1"),
        (256, 200, 250, false, true, "critic dx l1"),
        (25, 256, 250, true, false, "critic dW l0"),
        (256, 250, 25, false, true, "critic dx l0"),
        (150, 256, 7, true, false, "actor dW l2"),
        (256, 7, 150, false, true, "actor dx l2"),
        (200, 256, 150, true, false, "actor dW l1"),
        (256, 150, 200, false, true, "actor dx l1"),
        (18, 256, 200, true, false, "actor dW l0"),
        (17, 50, 3136, false, false, "conv fwd l0"),
        (32, 153, 2304, false, false, "conv fwd l1"),
        (32, 288, 1600, false, false, "conv fwd l2"),
        (17, 3136, 50, false, true, "conv dW l0"),
        (32, 2304, 153, false, true, "conv dW l1"),
        (32, 1600, 288, false, true, "conv dW l2"),
        (153, 32, 2304, true, false, "conv dcol l1"),
        (288, 32, 1600, true, false, "conv dcol l2"),
    ];
    println!(
        "{:14} {:14}  matrixmultiply          fast path            ratio",
        "", "m x k x n"
    );
    let (mut total_mm, mut total_fast, mut conv_mm, mut conv_fast) = (0.0, 0.0, 0.0, 0.0);
    for (m, k, n, at, bt, label) in shapes {
        let mm = time(m, k, n, at, bt, iters, false);
        let fast = time(m, k, n, at, bt, iters, true);
        let gflops = |us: f64| 2.0 * (m * k * n) as f64 / us / 1e3;
        println!(
            "{label:14} {m:4}x{k:4}x{n:4}: {mm:8.1} us {:6.1} GFLOP/s  {fast:8.1} us {:6.1} GFLOP/s  {:.2}x",
            gflops(mm),
            gflops(fast),
            mm / fast
        );
        if label.starts_with("conv") {
            (conv_mm, conv_fast) = (conv_mm + mm, conv_fast + fast);
        } else {
            (total_mm, total_fast) = (total_mm + mm, total_fast + fast);
        }
    }
    println!(
        "sum, the paper-size update's shapes: {total_mm:.0} us against {total_fast:.0} us ({:.2}x)",
        total_mm / total_fast
    );
    println!(
        "sum, stage 1's conv shapes (one half-batch): {conv_mm:.0} us against {conv_fast:.0} us ({:.2}x)",
        conv_mm / conv_fast
    );
}

//! GFLOP/s of matrixmultiply's `sgemm` on the 17 distinct GEMM shapes of one fast-path DDPG
//! update at the paper's sizes (batch 256; critic 25 -> 250 -> 200 -> 1, actor 18 -> 200 -> 150 ->
//! 7), each timed over repetitions, and the sum of one of each (a profiling aid). Backs
//! BENCHMARKS.md's "GEMM on the update's 17 shapes" (100-140 GFLOP/s with AVX-512, 33-34 with
//! AVX2 + FMA):
//!
//! `cargo run --release -p within-reach-experiments --example gemm_shapes -- [ITERS]`
//!
//! - `ITERS` (default 2000): timed repetitions per shape.
//!
//! Run time on 2 cores: about 3 s at the default (estimate from a 100-iteration run, one thread).
use std::time::Instant;

use within_reach_experiments::Args;

fn main() {
    let args = Args::parse("usage: gemm_shapes [ITERS]", &[]);
    let iters: usize = args.positional_or(0, "ITERS", 2000);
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
    ];
    let mut total = 0.0;
    for (m, k, n, at, bt, label) in shapes {
        let a = vec![0.5f32; m * k];
        let b = vec![0.25f32; k * n];
        let mut c = vec![0.0f32; m * n];
        let (rsa, csa) = if at { (1, m as isize) } else { (k as isize, 1) };
        let (rsb, csb) = if bt { (1, k as isize) } else { (n as isize, 1) };
        let t = Instant::now();
        for _ in 0..iters {
            // SAFETY: a, b and c hold m*k, k*n and m*n values, matching the strides.
            unsafe {
                matrixmultiply::sgemm(
                    m,
                    k,
                    n,
                    1.0,
                    a.as_ptr(),
                    rsa,
                    csa,
                    b.as_ptr(),
                    rsb,
                    csb,
                    0.0,
                    c.as_mut_ptr(),
                    n as isize,
                    1,
                );
            }
        }
        let us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
        total += us;
        println!(
            "{label:14} {m:4}x{k:4}x{n:4}: {us:7.1} us, {:6.1} GFLOP/s",
            2.0 * (m * k * n) as f64 / us / 1e3
        );
    }
    println!("sum of distinct shapes: {total:.0} us");
}

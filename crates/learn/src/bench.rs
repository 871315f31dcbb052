//! Speed figures for `within-reach bench learn`: the CLI only dispatches to [`run`].
//!
//! Measures, at the paper's sizes, the median wall time of one DDPG update on the fast path
//! (critic 25 -> 250 -> 200 -> 1, actor 18 -> 200 -> 150 -> 7, N_b = 256, Adam, soft update),
//! the same update through burn's autodiff, one conv step on burn, and the fixation stages'
//! conv DDPG update on the fast conv path and on burn.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use burn::tensor::{Tensor, TensorData};

use crate::activation::Activation;
use crate::burn_nets::{BurnActor, BurnDdpg, BurnMlp, ConvEncoder, ConvEncoderConfig, DeviceKind};
use crate::ddpg_config::DdpgConfig;
use crate::error::Result;
use crate::fast::MlpConfig;
use crate::mlp_ddpg::MlpDdpg;
use crate::replay::ReplayBuffer;

/// What to measure and how long.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BenchOptions {
    /// Timed DDPG updates (default 300), after `warmup` untimed ones.
    pub ddpg_iters: usize,
    /// Untimed warm-up iterations of each measurement (default 20).
    pub warmup: usize,
    /// Timed conv steps (default 30).
    pub conv_iters: usize,
    /// Also time the burn DDPG update at the same sizes (default true).
    pub burn_ddpg: bool,
    /// Also time the conv step and the conv DDPG update (default true).
    pub conv: bool,
    /// Seed of all generators (default 0).
    pub seed: u64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            ddpg_iters: 300,
            warmup: 20,
            conv_iters: 30,
            burn_ddpg: true,
            conv: true,
            seed: 0,
        }
    }
}

/// The figures, in milliseconds (medians) and updates per second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Median ms of one fast-path DDPG update at the paper's sizes, 1 thread.
    pub ddpg_update_ms: f64,
    /// Same figure, explicitly: 1 thread (the default, bit-for-bit deterministic).
    pub ddpg_update_ms_1_thread: f64,
    /// Median ms with 2 threads (`DdpgConfig::threads = 2`: the batch split in halves).
    pub ddpg_update_ms_2_threads: Option<f64>,
    /// 1000 / `ddpg_update_ms`.
    pub ddpg_updates_per_s: f64,
    /// 10th and 90th percentiles of the fast-path update, ms.
    pub ddpg_update_p10_p90_ms: (f64, f64),
    /// Median ms of the same update through burn's autodiff on the flex backend, if measured.
    pub burn_ddpg_update_ms: Option<f64>,
    /// Median ms of one conv step (batch 32, 2x48x48, 3 conv layers, 200 hidden, Adam), if
    /// measured.
    pub conv_step_ms: Option<f64>,
    /// Median ms of one burn DDPG update with conv encoders (default encoder, 2x64x64 images,
    /// batch 32, actor 200 -> 150 -> 7, critic 207 -> 250 -> 200 -> 1), if measured.
    pub conv_ddpg_update_ms: Option<f64>,
    /// Median ms of one update of the fixation stages' DDPG (see [`fixation_ddpg_config`]) on the
    /// fast conv path ([`crate::ConvDdpg`]), if measured.
    pub fixation_ddpg_update_ms_fast: Option<f64>,
    /// The same update on burn's autodiff, if measured (same run: compare the two as a ratio).
    pub fixation_ddpg_update_ms_burn: Option<f64>,
    /// Threads available to the process.
    pub available_threads: usize,
}

/// Median, 10th and 90th percentile of `samples` (ms).
pub fn percentiles(samples: &mut [f64]) -> (f64, f64, f64) {
    samples.sort_by(|a, b| a.partial_cmp(b).expect("timings are finite"));
    let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.1), at(0.9))
}

/// Times `f` `iters` times after `warmup` calls; returns the samples in ms.
pub fn time_ms(warmup: usize, iters: usize, mut f: impl FnMut()) -> Vec<f64> {
    for _ in 0..warmup {
        f();
    }
    (0..iters.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

/// A replay buffer at the paper's sizes filled with random transitions.
pub fn filled_replay(config: &DdpgConfig, n: usize, rng: &mut ChaCha8Rng) -> Result<ReplayBuffer> {
    use rand::Rng;
    let mut replay = ReplayBuffer::new(config.replay_capacity, config.obs_dim, config.action_dim)?;
    let mut s = vec![0.0; config.obs_dim];
    let mut a = vec![0.0; config.action_dim];
    let mut s2 = vec![0.0; config.obs_dim];
    for i in 0..n {
        s.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
        a.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
        s2.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
        replay.push(&s, &a, rng.random_range(-1.0..0.0), &s2, i % 97 == 0, i % 100 == 99)?;
    }
    Ok(replay)
}

/// Median ms of one fast-path update at `config`'s sizes, plus (p10, p90).
pub fn fast_ddpg_update_ms(config: &DdpgConfig, opts: &BenchOptions) -> Result<(f64, f64, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let replay = filled_replay(config, 10_000, &mut rng)?;
    let mut agent = MlpDdpg::new(config, &mut rng)?;
    let mut samples = time_ms(opts.warmup, opts.ddpg_iters, || {
        agent
            .update(&replay, &mut rng)
            .expect("replay holds enough transitions");
    });
    Ok(percentiles(&mut samples))
}

/// Median ms of one burn-path update at `config`'s sizes (no encoder: the same networks as the
/// fast path).
pub fn burn_ddpg_update_ms(config: &DdpgConfig, opts: &BenchOptions) -> Result<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let replay = filled_replay(config, 10_000, &mut rng)?;
    let mut agent = BurnDdpg::new(config, DeviceKind::Flex, &mut rng)?;
    let iters = (opts.ddpg_iters / 3).max(1);
    let mut samples = time_ms(opts.warmup.min(10), iters, || {
        agent
            .update(&replay, &mut rng)
            .expect("replay holds enough transitions");
    });
    Ok(percentiles(&mut samples).0)
}

/// The conv step's network: the encoder of [`conv_step_encoder`] and a linear head to 7 values.
pub fn conv_step_encoder() -> ConvEncoderConfig {
    ConvEncoderConfig {
        height: 48,
        width: 48,
        ..ConvEncoderConfig::default()
    }
}

/// Median ms of one conv step on burn: batch 32 of 2x48x48 images, 3 conv layers (16, 32, 32
/// channels, kernels 5/3/3, stride 2), 200 hidden features, a linear head to 7 outputs, MSE,
/// forward + backward + Adam.
pub fn conv_step_ms(opts: &BenchOptions) -> Result<f64> {
    use burn::optim::GradientsParams;
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let device = DeviceKind::Flex.autodiff_device();
    let enc = conv_step_encoder();
    let head = MlpConfig::new(vec![enc.features, 7], Activation::Relu, Activation::Identity);
    let mut net = BurnActor {
        encoder: Some(ConvEncoder::init(&enc, &mut rng, &device)?),
        head: BurnMlp::init(&head, &mut rng, &device)?,
        image_only: false,
        aux: None,
        aux_bottleneck: false,
    };
    let mut optim = burn::optim::AdamConfig::new().init();
    let batch = 32;
    let x: Vec<f32> = (0..batch * enc.pixels()).map(|_| rng.random_range(0.0..1.0)).collect();
    let y: Vec<f32> = (0..batch * 7).map(|_| rng.random_range(-1.0..1.0)).collect();
    let x = Tensor::<2>::from_data(TensorData::new(x, [batch, enc.pixels()]), &device);
    let y = Tensor::<2>::from_data(TensorData::new(y, [batch, 7]), &device);
    let mut samples = time_ms(opts.warmup.min(5), opts.conv_iters, || {
        let loss = (net.forward(x.clone()) - y.clone()).powi_scalar(2).mean();
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(1e-4, net.clone(), grads);
        let _ = crate::burn_nets::values(&loss); // wait for the result
    });
    Ok(percentiles(&mut samples).0)
}

/// Median ms of one conv DDPG update (see [`BenchReport::conv_ddpg_update_ms`]).
pub fn conv_ddpg_update_ms(opts: &BenchOptions) -> Result<f64> {
    let config = DdpgConfig {
        obs_dim: 2 * 64 * 64,
        batch_size: 32,
        replay_capacity: 1_000,
        encoder: Some(ConvEncoderConfig::default()),
        ..DdpgConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let replay = filled_replay(&config, 200, &mut rng)?;
    let mut agent = BurnDdpg::new(&config, DeviceKind::Flex, &mut rng)?;
    let mut samples = time_ms(opts.warmup.min(3), (opts.conv_iters / 3).max(1), || {
        agent
            .update(&replay, &mut rng)
            .expect("replay holds enough transitions");
    });
    Ok(percentiles(&mut samples).0)
}

/// The fixation stages' DDPG at their default sizes (stage 1's `FixationConfig::default().ddpg`,
/// restated here since this crate knows nothing of the stages): asymmetric, actor on 2x32x32
/// pixels (convs 17/32/32, kernels 5/3/3, strides 2/1/1, spatial soft-argmax, 128 features,
/// auxiliary head on 6 values, head 128 -> 3), critic on 9 values + 3 actions (128, 128),
/// batch 32; the stages' tests check it against their default (`replay_capacity` aside).
pub fn fixation_ddpg_config(backend: crate::ddpg_config::ConvBackend) -> DdpgConfig {
    let side = 32;
    DdpgConfig {
        obs_dim: 2 * side * side + 9,
        action_dim: 3,
        actor_hidden: vec![128],
        critic_hidden: vec![128, 128],
        gamma: 0.5,
        tau: 0.005,
        batch_size: 32,
        replay_capacity: 1_000,
        actor_adam: crate::fast::AdamConfig::with_lr(1e-3),
        critic_adam: crate::fast::AdamConfig::with_lr(1e-3),
        action_bounds: crate::inverting::ActionBounds::uniform(3, -0.12, 0.12),
        encoder: Some(ConvEncoderConfig {
            channels: 2,
            height: side,
            width: side,
            conv_channels: vec![17, 32, 32],
            kernels: vec![5, 3, 3],
            strides: vec![2, 1, 1],
            features: 128,
            spatial_softmax: true,
        }),
        asymmetric: true,
        actor_aux_targets: 6,
        actor_aux_weight: 10.0,
        conv_backend: backend,
        ..DdpgConfig::default()
    }
}

/// Median ms of one update of [`fixation_ddpg_config`] on `backend` with `threads` (the fast
/// path's batch shards; burn ignores it), through [`crate::Ddpg`].
pub fn fixation_ddpg_update_ms(
    backend: crate::ddpg_config::ConvBackend,
    threads: usize,
    opts: &BenchOptions,
) -> Result<f64> {
    let config = DdpgConfig {
        threads,
        ..fixation_ddpg_config(backend)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let replay = filled_replay(&config, 200, &mut rng)?;
    let mut agent = crate::ddpg::Ddpg::new(&config, &mut rng)?;
    let iters = match backend {
        crate::ddpg_config::ConvBackend::Fast => opts.conv_iters * 3,
        crate::ddpg_config::ConvBackend::Burn => opts.conv_iters,
    };
    let mut samples = time_ms(opts.warmup.min(5), iters.max(1), || {
        agent
            .update(&replay, &mut rng)
            .expect("replay holds enough transitions");
    });
    Ok(percentiles(&mut samples).0)
}

/// Runs the measurements.
pub fn run(opts: &BenchOptions) -> Result<BenchReport> {
    let config = DdpgConfig::default();
    let (med, p10, p90) = fast_ddpg_update_ms(&config, opts)?;
    let two = DdpgConfig {
        threads: 2,
        ..config.clone()
    };
    let (med2, _, _) = fast_ddpg_update_ms(&two, opts)?;
    let burn_ms = if opts.burn_ddpg {
        Some(burn_ddpg_update_ms(&config, opts)?)
    } else {
        None
    };
    let conv_ms = if opts.conv { Some(conv_step_ms(opts)?) } else { None };
    let conv_ddpg_ms = if opts.conv {
        Some(conv_ddpg_update_ms(opts)?)
    } else {
        None
    };
    let (fix_fast, fix_burn) = if opts.conv {
        use crate::ddpg_config::ConvBackend;
        (
            Some(fixation_ddpg_update_ms(ConvBackend::Fast, 1, opts)?),
            Some(fixation_ddpg_update_ms(ConvBackend::Burn, 1, opts)?),
        )
    } else {
        (None, None)
    };
    Ok(BenchReport {
        fixation_ddpg_update_ms_fast: fix_fast,
        fixation_ddpg_update_ms_burn: fix_burn,
        ddpg_update_ms: med,
        ddpg_update_ms_1_thread: med,
        ddpg_update_ms_2_threads: Some(med2),
        ddpg_updates_per_s: 1e3 / med,
        ddpg_update_p10_p90_ms: (p10, p90),
        burn_ddpg_update_ms: burn_ms,
        conv_step_ms: conv_ms,
        conv_ddpg_update_ms: conv_ddpg_ms,
        available_threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
    })
}

//! `h2oca bench`: training-step and inference times of the network on random data of its
//! shapes, medians of repeated runs in one process.

use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;
use h2oca_data::normalise::{Moments, Normaliser};
use h2oca_data::windows::{WindowOrigin, Windows};
use h2oca_model::burn::module::Module;
use h2oca_model::burn::prelude::{Device, Tensor};
use h2oca_model::burn::tensor::Distribution;
use h2oca_model::train::{Batch, TrainConfig, Trainer};
use h2oca_model::{Architecture, H2ocaConfig, Network, backend};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

#[derive(Args)]
#[command(
    about = "Time training steps and inference of the network",
    long_about = "Time the network with its default sizes (3,712,262 parameters) on random \
                  inputs of its shapes: a teacher-forced AdamW training step at batch 64 and \
                  256, inference (eval mode) at batch 1 (median and p99 latency) and at batch \
                  256, and the process's peak resident memory. Each figure is the median of \
                  repeated runs after warm-up runs. Beside them, the network's nominal work \
                  (89 MFLOP a window forward, three times that for a training step, every row \
                  counted as the original computes them) per second, and the machine's own \
                  matrix-multiply rate (a 1024^3 float32 product) to compare it with.",
    after_help = "Examples:\n  \
        h2oca bench\n  \
        h2oca bench --json --threads 1"
)]
pub struct BenchArgs {
    #[arg(long)]
    json: bool,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Training steps (and batch-256 inferences) timed per figure.
    #[arg(long, default_value_t = 10)]
    steps: usize,
    /// Batch-1 inferences timed.
    #[arg(long, default_value_t = 200)]
    inferences: usize,
    /// Untimed runs before each figure's timed ones (batch-1 inference: five times as many).
    #[arg(long, default_value_t = 2)]
    warm_up: usize,
    /// `cpu`, or a GPU backend built in (`cuda`, `wgpu`).
    #[arg(long, default_value = "cpu")]
    device: String,
}

#[derive(Serialize)]
struct Report {
    params: usize,
    backend: String,
    threads: usize,
    train_b64_ms: f64,
    train_b256_ms: f64,
    train_b64_windows_per_s: f64,
    train_b256_windows_per_s: f64,
    infer_b1_ms: f64,
    infer_b1_p99_ms: f64,
    infer_b256_ms: f64,
    infer_b256_windows_per_s: f64,
    /// The machine's matrix-multiply rate: a 1024^3 f32 product on the device, median.
    matmul_peak_gflops: f64,
    /// The network's nominal work (every row, as the original computes: 3x the forward pass
    /// for a training step) over the time it took.
    train_b64_gflops: f64,
    train_b256_gflops: f64,
    infer_b256_gflops: f64,
    peak_memory_mb: Option<f64>,
}

/// `b` windows of random inputs of the network's shapes.
fn random_windows(b: usize, config: &H2ocaConfig, rng: &mut ChaCha8Rng) -> Windows {
    let mut values = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| (rng.random::<f32>() - 0.5) * scale)
            .collect()
    };
    let w = config.window;
    Windows {
        width: w,
        pose: values(b * w * config.pose_dim, 0.1),
        joints: values(b * w * config.joint_dim, 0.02),
        object_rotation: values(b * w * 3, 0.05),
        object_translation: values(b * w * 3, 0.01),
        origin: vec![WindowOrigin { track: 0, start: 0 }; b],
    }
}

/// Milliseconds of each of `n` runs of `f`, after `warm_up` untimed ones.
fn time_ms(warm_up: usize, n: usize, mut f: impl FnMut()) -> Vec<f64> {
    for _ in 0..warm_up {
        f();
    }
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

/// GFLOP/s of a 1024 x 1024 by 1024 x 1024 product on `device`, median of 5 after 2.
fn matmul_peak_gflops(device: &Device) -> f64 {
    let n = 1024;
    let a = Tensor::<2>::random([n, n], Distribution::Default, device);
    let b = Tensor::<2>::random([n, n], Distribution::Default, device);
    let samples = time_ms(2, 5, || {
        let _ = a.clone().matmul(b.clone()).into_data();
    });
    2.0 * (n as f64).powi(3) / (quantile(&samples, 0.5) * 1e6)
}

/// The `q` quantile (nearest rank) of `samples`.
fn quantile(samples: &[f64], q: f64) -> f64 {
    let mut s = samples.to_vec();
    s.sort_by(f64::total_cmp);
    let i = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
    s[i]
}

/// Peak resident memory of this process (Linux), in MB.
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn identity_normaliser(config: &H2ocaConfig) -> Normaliser {
    Normaliser {
        pose: Moments::shift(config.pose_dim, 0.0),
        joints: Moments::shift(config.joint_dim, 0.0),
        object_rotation: Moments::shift(3, 0.0),
        object_translation: Moments::shift(3, 0.0),
    }
}

pub fn run(args: BenchArgs) -> Result<()> {
    if args.steps == 0 || args.inferences == 0 {
        bail!("--steps and --inferences must be at least 1");
    }
    if let Some(n) = args.threads {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| anyhow::anyhow!("setting {n} threads: {e}"))?;
    }
    let device = backend::device(&args.device).map_err(anyhow::Error::msg)?;
    let config = TrainConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let normaliser = identity_normaliser(&config.model);
    let mut trainer = Trainer::new(config.clone(), normaliser.clone(), &device);
    let mut train_ms = |b: usize, rng: &mut ChaCha8Rng| -> Result<f64> {
        let windows = random_windows(b, &config.model, rng);
        let mut failed = None;
        let samples = time_ms(args.warm_up, args.steps, || {
            if let Err(e) = trainer.train_step(&windows) {
                failed = Some(e);
            }
        });
        if let Some(e) = failed {
            bail!("a training step failed: {e}");
        }
        Ok(quantile(&samples, 0.5))
    };
    let train_b64_ms = train_ms(64, &mut rng)?;
    let train_b256_ms = train_ms(256, &mut rng)?;

    let network = Network::new(Architecture::H2oca, &config.model, &device);
    let infer = |windows: &Windows| {
        let batch = Batch::new(windows, Some(&normaliser), &device);
        let out = batch.predict_forced(&network);
        // Reading the result waits for the device.
        let _ = out.translation.into_data();
    };
    let one = random_windows(1, &config.model, &mut rng);
    let b1 = time_ms(5 * args.warm_up, args.inferences, || infer(&one));
    let many = random_windows(256, &config.model, &mut rng);
    let b256 = time_ms(args.warm_up, args.steps, || infer(&many));
    let infer_b256_ms = quantile(&b256, 0.5);
    let forward = config.model.forward_flops();
    // Windows times flops per window over milliseconds: GFLOP/s.
    let gflops = |windows: f64, flops: f64, ms: f64| windows * flops / (ms * 1e6);

    let report = Report {
        params: network.num_params(),
        backend: backend::describe(&args.device),
        threads: rayon::current_num_threads(),
        train_b64_ms,
        train_b256_ms,
        train_b64_windows_per_s: 64e3 / train_b64_ms,
        train_b256_windows_per_s: 256e3 / train_b256_ms,
        infer_b1_ms: quantile(&b1, 0.5),
        infer_b1_p99_ms: quantile(&b1, 0.99),
        infer_b256_ms,
        infer_b256_windows_per_s: 256e3 / infer_b256_ms,
        matmul_peak_gflops: matmul_peak_gflops(&device),
        train_b64_gflops: gflops(64.0, 3.0 * forward, train_b64_ms),
        train_b256_gflops: gflops(256.0, 3.0 * forward, train_b256_ms),
        infer_b256_gflops: gflops(256.0, forward, infer_b256_ms),
        peak_memory_mb: peak_memory_mb(),
    };
    if args.json {
        crate::emit(&serde_json::to_string_pretty(&report)?)
    } else {
        crate::emit(&format!(
            "{} parameters on {} with {} threads\n\
             training step: batch 64 {:.1} ms ({:.0} windows/s), batch 256 {:.1} ms ({:.0} windows/s)\n\
             inference: batch 1 {:.2} ms (p99 {:.2} ms), batch 256 {:.1} ms ({:.0} windows/s)\n\
             nominal work: training {:.0} and {:.0} GFLOP/s, inference {:.0} GFLOP/s \
             (matrix multiply on this machine: {:.0} GFLOP/s)\n\
             peak memory {}",
            report.params,
            report.backend,
            report.threads,
            report.train_b64_ms,
            report.train_b64_windows_per_s,
            report.train_b256_ms,
            report.train_b256_windows_per_s,
            report.infer_b1_ms,
            report.infer_b1_p99_ms,
            report.infer_b256_ms,
            report.infer_b256_windows_per_s,
            report.train_b64_gflops,
            report.train_b256_gflops,
            report.infer_b256_gflops,
            report.matmul_peak_gflops,
            report
                .peak_memory_mb
                .map_or("unknown".to_string(), |m| format!("{m:.0} MB"))
        ))
    }
}

//! `h2oca bench`: training-step and inference times of the network on random data of its
//! shapes, medians of repeated runs in one process.

use anyhow::{Result, bail};
use clap::Args;
use h2oca_pipeline::bench::{BenchSettings, bench};

#[derive(Args)]
#[command(
    about = "Time training steps and inference of the network",
    long_about = "Time the network with its default sizes (3,715,090 parameters) on random \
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
    let report = bench(&BenchSettings {
        steps: args.steps,
        inferences: args.inferences,
        warm_up: args.warm_up,
        device: args.device,
    })?;
    if args.json {
        crate::print::emit(&serde_json::to_string_pretty(&report)?)
    } else {
        crate::print::emit(&format!(
            "{} parameters on {} with {} threads\n\
             training step: batch 64 {:.1} ms ({:.0} windows/s), batch 256 {:.1} ms ({:.0} windows/s)\n\
             inference: batch 1 {:.2} ms (p99 {:.2} ms), batch 256 {:.1} ms ({:.0} windows/s)\n\
             inference windows/s by batch: {}\n\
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
            report
                .infer_by_batch
                .iter()
                .map(|r| format!("{} {:.0}", r.batch, r.windows_per_s))
                .collect::<Vec<_>>()
                .join(", "),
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

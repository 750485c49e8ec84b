//! `h2oca serve`: the streaming tracker over WebSocket; `h2oca bench-serve`: a bounded load
//! test of a server on this machine.

use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Args;
use h2oca_track::load::{self, LoadSettings};
use h2oca_track::server::{self, Limits, Shutdown};
use h2oca_track::stream::Model;

use h2oca_pipeline::body::load_body;
use h2oca_pipeline::tracker::{load_tracker, object_check};

#[derive(Args)]
#[command(
    about = "Serve the streaming tracker over WebSocket (JSON messages)",
    long_about = "Serve the streaming tracker over WebSocket: each connection is a session that \
                  starts with {\"type\":\"init\",\"object\":NAME,\"frames\":[8 frames of pose, \
                  betas, trans, obj_angle, obj_trans]} and then sends {\"type\":\"frame\",\"pose\":[72],\
                  \"betas\":[10],\"trans\":[3]} per frame, each answered by {\"type\":\"pose\",\
                  \"frame\":N,\"angle\":[3],\"trans\":[3],\"latency_us\":L}; {\"type\":\"observe\",\
                  \"obj_angle\":[3],\"obj_trans\":[3]} re-anchors. All sessions share one network \
                  (their frames are batched). Prints the address it listens on; SIGINT or SIGTERM \
                  closes every session and stops it.",
    after_help = "Examples:\n  \
        h2oca serve --model target/demo/h2oca --listen 127.0.0.1:8765\n  \
        h2oca serve --model runs/first --listen 127.0.0.1:0 --max-sessions 8 --objects ../shared/behave-sample/objects"
)]
pub struct ServeArgs {
    /// A run folder, or a model.safetensors written by `h2oca train`.
    #[arg(long)]
    model: PathBuf,
    /// Address and port (port 0: any free one).
    #[arg(long, default_value = "127.0.0.1:8765")]
    listen: String,
    /// Sessions served at once; more connections are told so and closed.
    #[arg(long, default_value_t = 64)]
    max_sessions: usize,
    /// Frames per second one session may send.
    #[arg(long, default_value_t = 120.0)]
    max_fps: f64,
    /// The largest message taken, in bytes.
    #[arg(long, default_value_t = 64 * 1024)]
    max_message_bytes: usize,
    /// `builtin`, or an SMPL / SMPL-H .npz, for the joints.
    #[arg(long, default_value = "builtin")]
    body: String,
    /// Forward passes run side by side (default: one per core).
    #[arg(long)]
    workers: Option<usize>,
    /// An objects folder (BEHAVE's layout): sessions may track the objects with a template
    /// there. Without it, BEHAVE's 20 objects.
    #[arg(long)]
    objects: Option<PathBuf>,
}

pub fn run(args: ServeArgs) -> Result<()> {
    if args.max_sessions == 0 || !positive(args.max_fps) || args.max_message_bytes < 1024 {
        bail!("--max-sessions and --max-fps must be positive, --max-message-bytes at least 1024");
    }
    let tracker = load_tracker(&args.model, "cpu")?;
    let model = Arc::new(Model::new(tracker, load_body(&args.body)?));
    let objects = object_check(args.objects.clone())?;
    let listener = TcpListener::bind(&args.listen)
        .with_context(|| format!("--listen {}: cannot listen there", args.listen))?;
    let address = listener.local_addr()?;
    let shutdown = Shutdown::default();
    {
        let shutdown = shutdown.clone();
        ctrlc::set_handler(move || shutdown.trigger()).context("installing the signal handler")?;
    }
    let limits = Limits {
        max_sessions: args.max_sessions,
        max_message_bytes: args.max_message_bytes,
        max_fps: args.max_fps,
        ..Limits::default()
    };
    let limits = Limits {
        workers: args.workers.unwrap_or(limits.workers).max(1),
        ..limits
    };
    crate::print::emit(&format!("listening on ws://{address}"))?;
    let log: server::Log = Arc::new(|line: &str| eprintln!("{line}"));
    let summary = server::serve(listener, model, limits, objects, log, shutdown)?;
    eprintln!(
        "stopped: {} sessions, {} refused, {} frames",
        summary.sessions, summary.refused, summary.frames
    );
    Ok(())
}

#[derive(Args)]
#[command(
    about = "Load a streaming server on this machine and report its latency",
    long_about = "Open --streams sessions to a server on this machine (loopback only), each \
                  sending a synthetic person's frames at --fps for --seconds, and report the \
                  per-frame latency seen by the clients (send to answer; median, p99, max), the \
                  server's own latency, frames sent and answered, and errors.",
    after_help = "Examples:\n  \
        h2oca bench-serve --url ws://127.0.0.1:8765 --streams 50 --fps 30 --seconds 20 --json\n  \
        h2oca bench-serve --url ws://localhost:8765 --streams 4 --fps 60 --seconds 5"
)]
pub struct BenchServeArgs {
    #[arg(long)]
    url: String,
    #[arg(long, default_value_t = 50)]
    streams: usize,
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// The object the sessions start with.
    #[arg(long, default_value = "boxmedium")]
    object: String,
    #[arg(long)]
    json: bool,
}

pub fn run_bench(args: BenchServeArgs) -> Result<()> {
    let report = load::run(&LoadSettings {
        url: args.url,
        streams: args.streams,
        fps: args.fps,
        seconds: args.seconds,
        object: args.object,
    })?;
    if args.json {
        crate::print::emit(&serde_json::to_string_pretty(&report)?)?;
    } else {
        let f = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.2} ms"));
        crate::print::emit(&format!(
            "{} streams at {} fps for {:.1} s: {} frames sent, {} answered, {} errors\n\
             latency (client, send to answer): median {}, p99 {}, max {}\n\
             latency (server, message to answer): median {}, p99 {}",
            report.streams,
            report.fps,
            report.seconds,
            report.frames_sent,
            report.frames_answered,
            report.errors,
            f(report.latency_ms.median),
            f(report.latency_ms.p99),
            f(report.latency_ms.max),
            f(report.server_latency_ms.median),
            f(report.server_latency_ms.p99),
        ))?;
        for e in &report.first_errors {
            eprintln!("error: {e}");
        }
    }
    if report.frames_answered == 0 {
        bail!("no frame was answered");
    }
    Ok(())
}

/// A finite number above zero.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

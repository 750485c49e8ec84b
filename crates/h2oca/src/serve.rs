//! `h2oca serve`: the streaming tracker over WebSocket; `h2oca bench-serve`: a bounded load
//! test of a server on this machine.

use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use h2oca_data::template::{is_known_object, load_template};
use h2oca_track::server::{self, Limits, Shutdown};
use h2oca_track::stream::Model;
use serde_json::{Value, json};
use tungstenite::Message;

use crate::body::load_model;
use crate::track::load_tracker;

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
    let model = Arc::new(Model::new(tracker, load_model(&args.body)?));
    let objects: server::ObjectCheck = match args.objects.clone() {
        None => Arc::new(|name: &str| {
            if is_known_object(name) {
                Ok(())
            } else {
                Err(format!("unknown object `{name}` (not one of BEHAVE's 20)"))
            }
        }),
        Some(dir) => {
            if !dir.is_dir() {
                bail!("--objects {}: not a folder", dir.display());
            }
            Arc::new(move |name: &str| {
                load_template(&dir, name)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            })
        }
    };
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
    crate::emit(&format!("listening on ws://{address}"))?;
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

/// What one client stream saw.
#[derive(Default)]
struct StreamReport {
    sent: u64,
    answered: u64,
    errors: Vec<String>,
    latency_us: Vec<u64>,
    server_us: Vec<u64>,
}

pub fn run_bench(args: BenchServeArgs) -> Result<()> {
    check_loopback(&args.url)?;
    if args.streams == 0 || args.streams > 1000 || !positive(args.fps) || !positive(args.seconds) {
        bail!("--streams must be 1 to 1000, --fps and --seconds positive");
    }
    if args.seconds > 600.0 {
        bail!("--seconds is at most 600 (a bounded load test)");
    }
    let started = Instant::now();
    let reports: Vec<StreamReport> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..args.streams)
            .map(|k| {
                let args = &args;
                scope.spawn(move || client_stream(args, k))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| StreamReport {
                    errors: vec!["client thread panicked".into()],
                    ..StreamReport::default()
                })
            })
            .collect()
    });
    let wall = started.elapsed().as_secs_f64();
    let mut latency: Vec<u64> = reports
        .iter()
        .flat_map(|r| r.latency_us.iter().copied())
        .collect();
    let mut on_server: Vec<u64> = reports
        .iter()
        .flat_map(|r| r.server_us.iter().copied())
        .collect();
    latency.sort_unstable();
    on_server.sort_unstable();
    let sent: u64 = reports.iter().map(|r| r.sent).sum();
    let answered: u64 = reports.iter().map(|r| r.answered).sum();
    let errors: Vec<&String> = reports.iter().flat_map(|r| &r.errors).collect();
    let ms = |v: &[u64], q: f64| -> Value {
        if v.is_empty() {
            Value::Null
        } else {
            let i = ((v.len() - 1) as f64 * q).round() as usize;
            json!(v[i] as f64 / 1000.0)
        }
    };
    let report = json!({
        "url": args.url,
        "streams": args.streams,
        "fps": args.fps,
        "seconds": wall,
        "frames_sent": sent,
        "frames_answered": answered,
        "errors": errors.len(),
        "first_errors": errors.iter().take(5).collect::<Vec<_>>(),
        "latency_ms": {"median": ms(&latency, 0.5), "p99": ms(&latency, 0.99), "max": ms(&latency, 1.0)},
        "server_latency_ms": {"median": ms(&on_server, 0.5), "p99": ms(&on_server, 0.99)},
    });
    if args.json {
        crate::emit(&serde_json::to_string_pretty(&report)?)?;
    } else {
        let f = |v: &Value| v.as_f64().map_or("-".into(), |x| format!("{x:.2} ms"));
        crate::emit(&format!(
            "{} streams at {} fps for {wall:.1} s: {sent} frames sent, {answered} answered, {} errors\n\
             latency (client, send to answer): median {}, p99 {}, max {}\n\
             latency (server, message to answer): median {}, p99 {}",
            args.streams,
            args.fps,
            errors.len(),
            f(&report["latency_ms"]["median"]),
            f(&report["latency_ms"]["p99"]),
            f(&report["latency_ms"]["max"]),
            f(&report["server_latency_ms"]["median"]),
            f(&report["server_latency_ms"]["p99"]),
        ))?;
        for e in errors.iter().take(5) {
            eprintln!("error: {e}");
        }
    }
    if answered == 0 {
        bail!("no frame was answered");
    }
    Ok(())
}

/// A finite number above zero.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Only a server on this machine is loaded.
fn check_loopback(url: &str) -> Result<()> {
    let rest = url
        .strip_prefix("ws://")
        .with_context(|| format!("--url {url}: expected ws://HOST:PORT"))?;
    let authority = rest.split('/').next().unwrap_or_default();
    let host = match authority.strip_prefix('[') {
        Some(v6) => v6.split(']').next().unwrap_or_default(),
        None => authority.rsplit_once(':').map_or(authority, |(h, _)| h),
    };
    let loopback = host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback());
    if !loopback {
        bail!(
            "--url {url}: bench-serve loads only a server on this machine (127.0.0.1, ::1 or localhost)"
        );
    }
    Ok(())
}

/// One client: init, then a frame every 1/fps s, each answer awaited.
fn client_stream(args: &BenchServeArgs, k: usize) -> StreamReport {
    let mut report = StreamReport::default();
    let mut ws = match tungstenite::connect(args.url.as_str()) {
        Ok((ws, _)) => ws,
        Err(e) => {
            report
                .errors
                .push(format!("stream {k}: cannot connect: {e}"));
            return report;
        }
    };
    let init = json!({
        "type": "init",
        "object": args.object,
        "frames": (0..8).map(|t| {
            let mut f = synthetic_frame(k, t);
            f["obj_angle"] = json!([0.1, 0.2, 0.3]);
            f["obj_trans"] = json!([0.2, 0.1, 2.5 + 0.01 * t as f64]);
            f
        }).collect::<Vec<_>>(),
    });
    match exchange(&mut ws, &init) {
        Ok(reply) if reply["type"] == "ready" => {}
        Ok(reply) => {
            report
                .errors
                .push(format!("stream {k}: init answered {reply}"));
            return report;
        }
        Err(e) => {
            report.errors.push(format!("stream {k}: init: {e}"));
            return report;
        }
    }
    let period = Duration::from_secs_f64(1.0 / args.fps);
    // Streams start spread over one period, as independent devices would.
    let start = Instant::now() + period.mul_f64(k as f64 / args.streams as f64);
    let end = start + Duration::from_secs_f64(args.seconds);
    let mut t = 8;
    loop {
        let due = start + period * (t - 8) as u32;
        if due >= end {
            break;
        }
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let mut frame = synthetic_frame(k, t);
        frame["type"] = json!("frame");
        let sent = Instant::now();
        report.sent += 1;
        match exchange(&mut ws, &frame) {
            Ok(reply) if reply["type"] == "pose" => {
                report.answered += 1;
                report.latency_us.push(sent.elapsed().as_micros() as u64);
                report.server_us.extend(reply["latency_us"].as_u64());
            }
            Ok(reply) => report
                .errors
                .push(format!("stream {k}: frame {t}: {reply}")),
            Err(e) => {
                report.errors.push(format!("stream {k}: frame {t}: {e}"));
                return report;
            }
        }
        t += 1;
    }
    let _ = ws.close(None);
    let _ = ws.flush();
    report
}

type Client = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

/// Sends `message` and reads the answer.
fn exchange(ws: &mut Client, message: &Value) -> Result<Value> {
    ws.send(Message::text(message.to_string()))?;
    loop {
        match ws.read()? {
            Message::Text(text) => return Ok(serde_json::from_str(text.as_str())?),
            Message::Close(frame) => bail!("closed by the server: {frame:?}"),
            _ => continue,
        }
    }
}

/// A person swaying and walking, frame `t` of stream `k` (SMPL pose, shape, translation).
fn synthetic_frame(k: usize, t: usize) -> Value {
    let phase = t as f64 / 30.0 * std::f64::consts::TAU * 0.5 + k as f64;
    let pose: Vec<f64> = (0..72)
        .map(|i| 0.15 * (phase + i as f64 * 0.7).sin() * if i < 3 { 0.3 } else { 1.0 })
        .collect();
    let betas: Vec<f64> = (0..10).map(|i| 0.1 * ((k + i) as f64).sin()).collect();
    json!({
        "pose": pose,
        "betas": betas,
        "trans": [0.3 * phase.sin(), 0.0, 2.5 + 0.01 * t as f64],
    })
}

//! A bounded load test of a streaming server on this machine: sessions that each send a
//! synthetic person's frames at a fixed rate, and the latency they see.

use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::{Value, json};
use tungstenite::Message;

/// The load: where, how many sessions, how fast, how long, with which object.
#[derive(Debug, Clone)]
pub struct LoadSettings {
    /// `ws://HOST:PORT` on this machine.
    pub url: String,
    pub streams: usize,
    pub fps: f64,
    pub seconds: f64,
    pub object: String,
}

/// Why a load cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadError {
    #[error("--url {0}: expected ws://HOST:PORT")]
    NotWebSocket(String),
    #[error(
        "--url {0}: bench-serve loads only a server on this machine (127.0.0.1, ::1 or localhost)"
    )]
    NotLoopback(String),
    #[error("--streams must be 1 to 1000, --fps and --seconds positive")]
    Size,
    #[error("--seconds is at most 600 (a bounded load test)")]
    TooLong,
}

/// Latency quantiles in milliseconds (`None` when nothing was answered).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Latency {
    pub median: Option<f64>,
    pub p99: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

/// What the load saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoadReport {
    pub url: String,
    pub streams: usize,
    pub fps: f64,
    /// The load's wall time.
    pub seconds: f64,
    pub frames_sent: u64,
    pub frames_answered: u64,
    pub errors: usize,
    pub first_errors: Vec<String>,
    /// Seen by the clients: send to answer.
    pub latency_ms: Latency,
    /// Seen by the server: message to answer.
    pub server_latency_ms: Latency,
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

/// Runs the load and gathers what every session saw.
pub fn run(settings: &LoadSettings) -> Result<LoadReport, LoadError> {
    check_loopback(&settings.url)?;
    if settings.streams == 0
        || settings.streams > 1000
        || !positive(settings.fps)
        || !positive(settings.seconds)
    {
        return Err(LoadError::Size);
    }
    if settings.seconds > 600.0 {
        return Err(LoadError::TooLong);
    }
    let started = Instant::now();
    let reports: Vec<StreamReport> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..settings.streams)
            .map(|k| scope.spawn(move || client_stream(settings, k)))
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
    let sorted = |of: fn(&StreamReport) -> &Vec<u64>| {
        let mut v: Vec<u64> = reports.iter().flat_map(|r| of(r).iter().copied()).collect();
        v.sort_unstable();
        v
    };
    let (latency, on_server) = (sorted(|r| &r.latency_us), sorted(|r| &r.server_us));
    let ms = |v: &[u64], q: f64| -> Option<f64> {
        let i = ((v.len().checked_sub(1)?) as f64 * q).round() as usize;
        Some(v[i] as f64 / 1000.0)
    };
    let errors: Vec<String> = reports.iter().flat_map(|r| r.errors.clone()).collect();
    Ok(LoadReport {
        url: settings.url.clone(),
        streams: settings.streams,
        fps: settings.fps,
        seconds: wall,
        frames_sent: reports.iter().map(|r| r.sent).sum(),
        frames_answered: reports.iter().map(|r| r.answered).sum(),
        errors: errors.len(),
        first_errors: errors.into_iter().take(5).collect(),
        latency_ms: Latency {
            median: ms(&latency, 0.5),
            p99: ms(&latency, 0.99),
            max: ms(&latency, 1.0),
        },
        server_latency_ms: Latency {
            median: ms(&on_server, 0.5),
            p99: ms(&on_server, 0.99),
            max: None,
        },
    })
}

/// A finite number above zero.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Only a server on this machine is loaded.
fn check_loopback(url: &str) -> Result<(), LoadError> {
    let rest = url
        .strip_prefix("ws://")
        .ok_or_else(|| LoadError::NotWebSocket(url.to_string()))?;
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
        return Err(LoadError::NotLoopback(url.to_string()));
    }
    Ok(())
}

/// One client: init, then a frame every 1/fps s, each answer awaited.
fn client_stream(args: &LoadSettings, k: usize) -> StreamReport {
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

/// Why an exchange with the server failed.
#[derive(Debug, thiserror::Error)]
enum ExchangeError {
    #[error(transparent)]
    Socket(#[from] tungstenite::Error),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error("closed by the server: {0}")]
    Closed(String),
}

/// Sends `message` and reads the answer.
fn exchange(ws: &mut Client, message: &Value) -> Result<Value, ExchangeError> {
    ws.send(Message::text(message.to_string()))?;
    loop {
        match ws.read()? {
            Message::Text(text) => return Ok(serde_json::from_str(text.as_str())?),
            Message::Close(frame) => return Err(ExchangeError::Closed(format!("{frame:?}"))),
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

//! The streaming tracker over WebSocket: a session per connection, JSON messages, one network
//! shared by all sessions through batching inference threads.
//!
//! Client messages (text frames):
//! - `{"type":"init","object":NAME,"frames":[8 x {"pose":[72],"betas":[10],"trans":[3],
//!   "obj_angle":[3],"obj_trans":[3]}]}` starts (or restarts) the session's stream, answered by
//!   `{"type":"ready","session":ID}`;
//! - `{"type":"frame","pose":[72],"betas":[10],"trans":[3]}`, answered by
//!   `{"type":"pose","frame":N,"angle":[3],"trans":[3],"latency_us":L}`;
//! - `{"type":"observe","obj_angle":[3],"obj_trans":[3]}` re-anchors the stream at its newest
//!   frame, answered by `{"type":"observed","frame":N}`.
//!
//! A message the server cannot take is answered by `{"type":"error","message":...}` naming the
//! problem, and the session goes on. Over the message size limit the connection is closed with
//! code 1009 and a reason; a connection over the session limit is told so and closed with 1013.

use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use h2oca_data::windows::Windows;
use h2oca_geometry::Vec3;
use serde::Deserialize;
use serde_json::json;
use tungstenite::protocol::WebSocketConfig;
use tungstenite::protocol::frame::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

use crate::Rows;
use crate::stream::{HumanFrame, Model, ObjectPose, StartFrame, Stream, StreamError};

/// What one server allows.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Connections served at once.
    pub max_sessions: usize,
    /// The largest message taken, in bytes.
    pub max_message_bytes: usize,
    /// Frames per second a session may send (a burst of one second's worth is allowed).
    pub max_fps: f64,
    /// Windows per forward pass of the network.
    pub max_batch: usize,
    /// Forward passes run side by side (the CPU backend runs one pass on one core at these
    /// sizes).
    pub workers: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 64,
            max_message_bytes: 64 * 1024,
            max_fps: 120.0,
            max_batch: 256,
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// Which object names a session may track (`Err` says why not).
pub type ObjectCheck = Arc<dyn Fn(&str) -> Result<(), UnknownObject> + Send + Sync>;

/// An object a session may not track, from an [`ObjectCheck`]: its name, and why, which is
/// what the client is told (after `init: `).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{why}")]
pub struct UnknownObject {
    pub name: String,
    pub why: String,
}

impl UnknownObject {
    pub fn new(name: impl Into<String>, why: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            why: why.into(),
        }
    }
}

/// A client's message that does not parse or holds a bad value (see [`Request::parse`]).
#[derive(Debug, thiserror::Error)]
pub enum BadMessage {
    #[error("malformed message: {0}")]
    Malformed(serde_json::Error),
    #[error("init: frames[{index}]: {why}")]
    InitFrame { index: usize, why: BadValue },
    #[error("frame: {0}")]
    Frame(BadValue),
    #[error("observe: {0}")]
    Observe(BadValue),
}

/// A field of a message with the wrong number of values, or one that is not a number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BadValue {
    #[error("`{what}` has {found} values, expected {expected}")]
    Length {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("`{what}`[{index}] is not a finite number")]
    NotFinite { what: &'static str, index: usize },
    #[error("`{what}`[{index}] is {value}: no {kind} is beyond {bound} in magnitude")]
    OutOfRange {
        what: &'static str,
        index: usize,
        value: f64,
        kind: &'static str,
        bound: f64,
    },
}

// Rotation vectors of any finite length are rotations: the stream takes each as the
// equivalent nearest to its previous frame's, so that the component-wise offsets the network
// reads never jump by whole turns (`stream::Stream`).
/// The largest translation a frame may hold, in metres: a person or object this far from the
/// camera cannot be seen.
pub const MAX_TRANSLATION_M: f64 = 100.0;
/// The largest shape coefficient, in standard deviations of the body model's shape space.
pub const MAX_BETA: f64 = 10.0;

/// Why a message was not answered as asked; what the client is sent in an `error` message.
/// The reasons are in the messages rather than `source`s: a chain would say them twice.
#[derive(Debug, thiserror::Error)]
enum Refusal {
    #[error(transparent)]
    Message(#[from] BadMessage),
    #[error("binary messages are not part of the protocol: send JSON text")]
    Binary,
    #[error("init: {0}")]
    Object(UnknownObject),
    #[error("init: {0}")]
    Init(StreamError),
    #[error("frame before init: send an init message first")]
    FrameBeforeInit,
    #[error("frame rate over {0} frames per second: frame dropped")]
    FrameRate(f64),
    #[error("frame: {0}")]
    Frame(StreamError),
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error("observe before init: send an init message first")]
    ObserveBeforeInit,
    #[error("observe: {0}")]
    Observe(StreamError),
}

/// Where the server's lines go.
pub type Log = Arc<dyn Fn(&str) + Send + Sync>;

/// Asks a running server to stop: it stops accepting, closes every session (code 1001) and
/// returns.
#[derive(Debug, Clone, Default)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    pub fn trigger(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn is_triggered(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// What a server did, when it returns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Summary {
    pub sessions: u64,
    pub refused: u64,
    pub frames: u64,
}

/// How often blocked reads and the accept loop look at the shutdown flag.
const POLL: Duration = Duration::from_millis(50);

/// Serves `listener` until `shutdown` is triggered; every session has ended when it returns.
pub fn serve(
    listener: TcpListener,
    model: Arc<Model>,
    limits: Limits,
    objects: ObjectCheck,
    log: Log,
    shutdown: Shutdown,
) -> io::Result<Summary> {
    listener.set_nonblocking(true)?;
    let (jobs, queue) = mpsc::channel::<Job>();
    let queue = Arc::new(Mutex::new(queue));
    let workers = (0..limits.workers.max(1))
        .map(|k| {
            let (model, queue) = (Arc::clone(&model), Arc::clone(&queue));
            std::thread::Builder::new()
                .name(format!("h2oca-inference-{k}"))
                .spawn(move || inference(&model, &queue, limits.max_batch.max(1)))
        })
        .collect::<io::Result<Vec<_>>>()?;
    let active = Arc::new(AtomicUsize::new(0));
    let ids = AtomicU64::new(0);
    let frames = Arc::new(AtomicU64::new(0));
    let mut summary = Summary::default();
    let mut sessions = Vec::new();
    while !shutdown.is_triggered() {
        let (stream, peer) = match listener.accept() {
            Ok(accepted) => accepted,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                std::thread::sleep(POLL);
                continue;
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => {
                log(&format!("accept failed: {e}"));
                std::thread::sleep(POLL);
                continue;
            }
        };
        sessions.retain(|s: &std::thread::JoinHandle<()>| !s.is_finished());
        let full = active.load(Ordering::SeqCst) >= limits.max_sessions;
        let id = ids.fetch_add(1, Ordering::SeqCst) + 1;
        if full {
            summary.refused += 1;
        } else {
            summary.sessions += 1;
            active.fetch_add(1, Ordering::SeqCst);
        }
        let session = Session {
            id,
            peer,
            model: Arc::clone(&model),
            limits,
            objects: Arc::clone(&objects),
            log: Arc::clone(&log),
            shutdown: shutdown.clone(),
            jobs: jobs.clone(),
            frames: Arc::clone(&frames),
        };
        let active = Arc::clone(&active);
        sessions.push(
            std::thread::Builder::new()
                .name(format!("h2oca-session-{id}"))
                .spawn(move || {
                    if full {
                        session.refuse(stream);
                    } else {
                        session.run(stream);
                        active.fetch_sub(1, Ordering::SeqCst);
                    }
                })?,
        );
    }
    for s in sessions {
        let _ = s.join();
    }
    drop(jobs);
    for worker in workers {
        let _ = worker.join();
    }
    summary.frames = frames.load(Ordering::SeqCst);
    Ok(summary)
}

/// One window to predict, and where its rows go.
struct Job {
    windows: Windows,
    reply: mpsc::Sender<Rows>,
}

/// Runs the network on whatever windows are waiting, up to `max_batch` at a time, until every
/// sender is gone. Workers take turns at the queue: one collects a batch while the others
/// compute theirs.
fn inference(model: &Model, queue: &Mutex<mpsc::Receiver<Job>>, max_batch: usize) {
    loop {
        let jobs = {
            let Ok(queue) = queue.lock() else { return };
            let Ok(first) = queue.recv() else { return };
            let mut jobs = vec![first];
            while jobs.len() < max_batch {
                match queue.try_recv() {
                    Ok(job) => jobs.push(job),
                    Err(_) => break,
                }
            }
            jobs
        };
        let mut batch = Windows {
            width: jobs[0].windows.width,
            ..Windows::default()
        };
        for job in &jobs {
            batch.append(&job.windows);
        }
        let rows = model.predict(&batch);
        let (width, masked) = (batch.width, model.masked());
        for (k, job) in jobs.into_iter().enumerate() {
            // A session that has gone away no longer listens.
            let _ = job.reply.send(rows.window(k, width, masked));
        }
    }
}

/// One connection.
struct Session {
    id: u64,
    peer: SocketAddr,
    model: Arc<Model>,
    limits: Limits,
    objects: ObjectCheck,
    log: Log,
    shutdown: Shutdown,
    jobs: mpsc::Sender<Job>,
    frames: Arc<AtomicU64>,
}

/// A session's tracker and what it has done.
struct State {
    stream: Option<Stream>,
    object: String,
    frames: u64,
    errors: u64,
    bucket: TokenBucket,
    reply: (mpsc::Sender<Rows>, mpsc::Receiver<Rows>),
}

impl Session {
    fn handshake(&self, stream: TcpStream) -> Option<WebSocket<TcpStream>> {
        stream.set_nonblocking(false).ok()?;
        stream
            .set_write_timeout(Some(Duration::from_secs(5)))
            .ok()?;
        stream.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
        let _ = stream.set_nodelay(true);
        let config = WebSocketConfig::default()
            .max_message_size(Some(self.limits.max_message_bytes))
            .max_frame_size(Some(self.limits.max_message_bytes));
        match tungstenite::accept_with_config(stream, Some(config)) {
            Ok(ws) => {
                ws.get_ref().set_read_timeout(Some(POLL)).ok()?;
                Some(ws)
            }
            Err(e) => {
                (self.log)(&format!(
                    "connection {} from {}: handshake failed: {e}",
                    self.id, self.peer
                ));
                None
            }
        }
    }

    /// Tells a connection over the limit so, and closes it.
    fn refuse(self, stream: TcpStream) {
        let Some(mut ws) = self.handshake(stream) else {
            return;
        };
        let message = format!(
            "server full: {} sessions at once (its --max-sessions); try again later",
            self.limits.max_sessions
        );
        let _ = ws.send(error(&message));
        close(&mut ws, CloseCode::Again, "server full");
        (self.log)(&format!(
            "connection {} from {}: refused, server full",
            self.id, self.peer
        ));
    }

    fn run(self, stream: TcpStream) {
        let Some(mut ws) = self.handshake(stream) else {
            return;
        };
        let started = Instant::now();
        let mut state = State {
            stream: None,
            object: String::new(),
            frames: 0,
            errors: 0,
            bucket: TokenBucket::new(self.limits.max_fps),
            reply: mpsc::channel(),
        };
        let ended = loop {
            if self.shutdown.is_triggered() {
                close(&mut ws, CloseCode::Away, "server shutting down");
                break "server shut down".to_string();
            }
            let message = match ws.read() {
                Ok(m) => m,
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    continue;
                }
                Err(tungstenite::Error::Capacity(e)) => {
                    let reason = format!("message over {} bytes", self.limits.max_message_bytes);
                    let _ = ws.send(error(&format!("{reason} ({e}); closing")));
                    close(&mut ws, CloseCode::Size, &reason);
                    break format!("closed: {reason}");
                }
                Err(tungstenite::Error::Protocol(
                    tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
                )) => break "connection lost (no closing handshake)".to_string(),
                Err(tungstenite::Error::Protocol(e)) => {
                    close(&mut ws, CloseCode::Protocol, "WebSocket protocol error");
                    break format!("closed: protocol error ({e})");
                }
                Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                    break "closed by the client".to_string();
                }
                Err(e) => break format!("connection lost ({e})"),
            };
            let received = Instant::now();
            let answer = match message {
                Message::Text(text) => self.handle(&mut state, text.as_str(), received),
                Message::Binary(_) => Err(Refusal::Binary),
                Message::Close(_) => break "closed by the client".to_string(),
                _ => continue,
            };
            let reply = answer.unwrap_or_else(|refusal| {
                state.errors += 1;
                error(&refusal.to_string())
            });
            if let Err(e) = ws.send(reply) {
                break format!("connection lost ({e})");
            }
        };
        let object = if state.object.is_empty() {
            "none".to_string()
        } else {
            state.object.clone()
        };
        (self.log)(&format!(
            "session {} from {}: object {object}, {} frames, {} errors, {:.1} s, {ended}",
            self.id,
            self.peer,
            state.frames,
            state.errors,
            started.elapsed().as_secs_f64()
        ));
    }

    /// The answer to one text message.
    fn handle(&self, state: &mut State, text: &str, received: Instant) -> Result<Message, Refusal> {
        match Request::parse(text)? {
            Request::Init { object, frames } => {
                (self.objects)(&object).map_err(Refusal::Object)?;
                let stream = Stream::new(&self.model, &frames).map_err(Refusal::Init)?;
                state.stream = Some(stream);
                state.object = object;
                Ok(text_message(json!({"type": "ready", "session": self.id})))
            }
            Request::Frame(human) => {
                let Some(stream) = state.stream.as_mut() else {
                    return Err(Refusal::FrameBeforeInit);
                };
                if !state.bucket.take() {
                    return Err(Refusal::FrameRate(self.limits.max_fps));
                }
                let windows = stream
                    .prepare(&self.model, &human)
                    .map_err(Refusal::Frame)?;
                let rows = self.predict(state, windows);
                let stream = state.stream.as_mut().expect("checked above");
                let pose = match rows {
                    Some(rows) => stream.complete(&rows).map_err(Refusal::Frame)?,
                    None => return Err(Refusal::ShuttingDown),
                };
                state.frames += 1;
                self.frames.fetch_add(1, Ordering::Relaxed);
                Ok(text_message(json!({
                    "type": "pose",
                    "frame": stream.frame(),
                    "angle": pose.rotation.as_slice(),
                    "trans": pose.translation.as_slice(),
                    "latency_us": received.elapsed().as_micros() as u64,
                })))
            }
            Request::Observe(pose) => {
                let Some(stream) = state.stream.as_mut() else {
                    return Err(Refusal::ObserveBeforeInit);
                };
                stream.observe(&pose).map_err(Refusal::Observe)?;
                Ok(text_message(
                    json!({"type": "observed", "frame": stream.frame()}),
                ))
            }
        }
    }

    /// The network's rows for one window, through the inference thread.
    fn predict(&self, state: &State, windows: Windows) -> Option<Rows> {
        let job = Job {
            windows,
            reply: state.reply.0.clone(),
        };
        self.jobs.send(job).ok()?;
        state.reply.1.recv().ok()
    }
}

/// Frames per second with a burst of one second.
struct TokenBucket {
    rate: f64,
    tokens: f64,
    at: Instant,
}

impl TokenBucket {
    fn new(rate: f64) -> Self {
        Self {
            rate,
            tokens: rate,
            at: Instant::now(),
        }
    }

    fn take(&mut self) -> bool {
        let now = Instant::now();
        self.tokens =
            (self.tokens + now.duration_since(self.at).as_secs_f64() * self.rate).min(self.rate);
        self.at = now;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// A client's message, parsed and checked (lengths, finite numbers); what it asks of a
/// session (an object that exists, a stream started) is the session's to check.
// A request is matched as soon as it is parsed, never stored: a frame stays unboxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    Init {
        object: String,
        frames: Vec<StartFrame>,
    },
    Frame(HumanFrame),
    Observe(ObjectPose),
}

impl Request {
    /// Parses one text message; the error's text is the message to send back.
    pub fn parse(text: &str) -> Result<Self, BadMessage> {
        let incoming: Incoming = serde_json::from_str(text).map_err(BadMessage::Malformed)?;
        Ok(match incoming {
            Incoming::Init { object, frames } => Request::Init {
                object,
                frames: frames
                    .iter()
                    .enumerate()
                    .map(|(index, f)| {
                        f.parse()
                            .map_err(|why| BadMessage::InitFrame { index, why })
                    })
                    .collect::<Result<_, _>>()?,
            },
            Incoming::Frame(frame) => Request::Frame(frame.parse().map_err(BadMessage::Frame)?),
            Incoming::Observe {
                obj_angle,
                obj_trans,
            } => {
                Request::Observe(object_pose(&obj_angle, &obj_trans).map_err(BadMessage::Observe)?)
            }
        })
    }
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum Incoming {
    Init {
        object: String,
        frames: Vec<InitFrame>,
    },
    Frame(FrameMessage),
    Observe {
        obj_angle: Vec<f64>,
        obj_trans: Vec<f64>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameMessage {
    pose: Vec<f64>,
    betas: Vec<f64>,
    trans: Vec<f64>,
}

impl FrameMessage {
    fn parse(&self) -> Result<HumanFrame, BadValue> {
        human_frame(&self.pose, &self.betas, &self.trans)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InitFrame {
    pose: Vec<f64>,
    betas: Vec<f64>,
    trans: Vec<f64>,
    obj_angle: Vec<f64>,
    obj_trans: Vec<f64>,
}

impl InitFrame {
    fn parse(&self) -> Result<StartFrame, BadValue> {
        Ok(StartFrame {
            human: human_frame(&self.pose, &self.betas, &self.trans)?,
            object: object_pose(&self.obj_angle, &self.obj_trans)?,
        })
    }
}

/// A person's frame as sent, checked: every value finite, translations and shape within
/// their bounds.
fn human_frame(pose: &[f64], betas: &[f64], trans: &[f64]) -> Result<HumanFrame, BadValue> {
    Ok(HumanFrame {
        pose: fixed(pose, "pose")?,
        betas: bounded(
            fixed(betas, "betas")?,
            "betas",
            "shape coefficient",
            MAX_BETA,
        )?,
        trans: translation(trans, "trans")?,
    })
}

/// An object's pose as sent, checked.
fn object_pose(angle: &[f64], trans: &[f64]) -> Result<ObjectPose, BadValue> {
    let angle = fixed::<3>(angle, "obj_angle")?;
    Ok(ObjectPose {
        rotation: Vec3::from(angle),
        translation: translation(trans, "obj_trans")?,
    })
}

/// `values`, each at most `bound` in magnitude.
fn bounded<const N: usize>(
    values: [f64; N],
    what: &'static str,
    kind: &'static str,
    bound: f64,
) -> Result<[f64; N], BadValue> {
    match values.iter().position(|x| x.abs() > bound) {
        Some(index) => Err(BadValue::OutOfRange {
            what,
            index,
            value: values[index],
            kind,
            bound,
        }),
        None => Ok(values),
    }
}

/// A translation within [`MAX_TRANSLATION_M`].
fn translation(values: &[f64], what: &'static str) -> Result<Vec3, BadValue> {
    bounded(
        fixed::<3>(values, what)?,
        what,
        "translation",
        MAX_TRANSLATION_M,
    )
    .map(Vec3::from)
}

fn fixed<const N: usize>(values: &[f64], what: &'static str) -> Result<[f64; N], BadValue> {
    let array: [f64; N] = values.try_into().map_err(|_| BadValue::Length {
        what,
        found: values.len(),
        expected: N,
    })?;
    if let Some(index) = array.iter().position(|x| !x.is_finite()) {
        return Err(BadValue::NotFinite { what, index });
    }
    Ok(array)
}

fn text_message(value: serde_json::Value) -> Message {
    Message::text(value.to_string())
}

fn error(message: &str) -> Message {
    text_message(json!({"type": "error", "message": message}))
}

/// Closes with `code` and `reason`, and waits briefly for the client's answer.
fn close(ws: &mut WebSocket<TcpStream>, code: CloseCode, reason: &str) {
    let frame = CloseFrame {
        code,
        reason: reason.to_string().into(),
    };
    if ws.close(Some(frame)).is_err() {
        return;
    }
    let until = Instant::now() + Duration::from_secs(1);
    while Instant::now() < until {
        match ws.read() {
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) => {}
            Err(_) => break,
        }
    }
}

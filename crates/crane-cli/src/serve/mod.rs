//! `crane serve FILE [--listen ADDR] [--public]`: the file's simulated crane live in the browser.
//!
//! The crane runs in real time on a thread of its own ([`live::Live`], one sample per `Ts` of
//! the wall clock); an HTTP server (axum on a one-thread tokio runtime) serves the page and a
//! WebSocket (`/ws`) over which every page receives the crane's state 25 times a second and the
//! page that drives sends the operator's stick, targets, the sway-suppression switch, stop and
//! reset (JSON messages, listed in [`message`]). `/state` gives the latest state
//! to a script.
//!
//! Who may drive: the server binds to loopback unless `--public` is given; driving needs the
//! token printed at the start (the page takes it from its address's `#token=…`, which no HTTP
//! request carries), and one page drives at a time (the first to present the token; the seat is
//! free again when it closes). Every other page watches. A WebSocket from a page of another
//! origin is refused, and on loopback so is a request whose `Host` is not a loopback name (a DNS
//! rebinding). A malformed, binary or oversized message closes that connection and nothing
//! else. The page's Content-Security-Policy allows scripts, styles and connections from its own
//! origin only; the scripts are files of their own (no inline code).

pub(crate) mod live;
pub(crate) mod message;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde_json::json;

use crate::{errln, outln, Failure};
use live::{Live, Request};
use message::ClientMessage;

/// The largest message a page may send \[bytes\]: a stick or a target is well under 200.
pub(crate) const MAX_MESSAGE: usize = 4096;

/// How often the pages get the state \[s\].
const PUBLISH_S: f64 = 0.04;

/// The arguments of `crane serve`.
#[derive(clap::Args)]
pub(crate) struct ServeArgs {
    /// Experiment file (TOML): the crane, its method (one with a manual mode), the start.
    file: PathBuf,
    #[command(flatten)]
    method: crate::MethodChoice,
    /// Address to listen on; port 0 picks a free one (printed).
    #[arg(long, default_value = "127.0.0.1:8421")]
    listen: SocketAddr,
    /// Allow --listen on an address other than loopback: every host that reaches it may watch
    /// (driving still needs the printed token).
    #[arg(long)]
    public: bool,
}

const HTML: &str = include_str!("../../assets/serve/serve.html");
const JS: &str = include_str!("../../assets/serve/serve.js");
const CSS: &str = include_str!("../../assets/serve/serve.css");

/// The page's Content-Security-Policy: its own origin's scripts, styles and WebSocket only; no
/// inline script, no frame, no form, no plugin.
pub(crate) const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; connect-src 'self'; \
     img-src 'self' data: blob:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// A request of a page to the crane's thread, with where the answer goes.
struct Job {
    request: Request,
    page: u64,
    reply: tokio::sync::oneshot::Sender<Result<String, String>>,
}

/// What the connections share.
struct Shared {
    token: String,
    /// The page that drives, if any.
    seat: Mutex<Option<u64>>,
    watchers: AtomicUsize,
    next_page: AtomicU64,
    jobs: mpsc::Sender<Job>,
    state: tokio::sync::watch::Receiver<Arc<String>>,
    /// The fixed part of the page's first message: the crane, its room, limits and units.
    hello: serde_json::Value,
    /// Set when the server stops.
    stop: AtomicBool,
    /// The server listens on loopback: requests must name a loopback host.
    loopback: bool,
}

impl Shared {
    fn driver(&self) -> Option<u64> {
        *self.seat.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Runs `crane serve`.
pub(crate) fn serve(a: ServeArgs) -> Result<(), Failure> {
    let exp = crate::with_method(crate::load(&a.file)?, a.method.chosen())?;
    if !a.listen.ip().is_loopback() && !a.public {
        return Err(Failure::BadInput(format!(
            "--listen {}: not a loopback address; every host that reaches it could watch the crane: \
             add --public to listen there (driving still needs the token)",
            a.listen
        )));
    }
    if exp.operator.is_some() {
        errln!(
            "note: {}: the file's [[operator]] script is not played; the stick is the page's",
            a.file.display()
        );
    }
    let live = Live::new(exp).map_err(|m| Failure::BadInput(format!("{}: {m}", a.file.display())))?;
    let hello = hello_of(&live);
    let token = token()?;
    let (jobs_tx, jobs_rx) = mpsc::channel::<Job>();
    let (state_tx, state_rx) = tokio::sync::watch::channel(Arc::new(live.snapshot().to_string()));
    let shared = Arc::new(Shared {
        token,
        seat: Mutex::new(None),
        watchers: AtomicUsize::new(0),
        next_page: AtomicU64::new(1),
        jobs: jobs_tx,
        state: state_rx,
        hello,
        stop: AtomicBool::new(false),
        loopback: a.listen.ip().is_loopback(),
    });
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| Failure::Other(format!("cannot start the server's runtime: {e}")))?;
    let listener = rt
        .block_on(tokio::net::TcpListener::bind(a.listen))
        .map_err(|e| Failure::Other(format!("cannot listen on {}: {e}", a.listen)))?;
    let local = listener.local_addr().map_err(|e| Failure::Other(e.to_string()))?;
    let method = live.experiment().method_name();
    let ts_ms = live.ts() * 1e3;
    outln!("crane serve: {}, method {method}, Ts = {ts_ms} ms", a.file.display());
    outln!("  watch: http://{local}/");
    outln!("  drive: http://{local}/#token={}", shared.token);
    outln!("Ctrl-C stops the server.");
    if !local.ip().is_loopback() {
        errln!("warning: listening on {local}, not loopback: any host that reaches it may watch");
    }
    let crane = {
        let shared = shared.clone();
        std::thread::Builder::new()
            .name("crane".into())
            .spawn(move || crane_loop(live, jobs_rx, state_tx, &shared))
            .map_err(|e| Failure::Other(format!("cannot start the crane's thread: {e}")))?
    };
    let app = router(shared.clone());
    let stopping = {
        let shared = shared.clone();
        async move {
            while !crate::interrupted() && !shared.stop.load(Ordering::SeqCst) {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        }
    };
    let served = rt.block_on(async {
        axum::serve(listener, app.into_make_service()).with_graceful_shutdown(stopping).await
    });
    shared.stop.store(true, Ordering::SeqCst);
    let crashed = crane.join().is_err();
    // The pages' connections see the state's channel close and say goodbye (1001).
    rt.block_on(async {
        let until = Instant::now() + Duration::from_secs(1);
        while shared.watchers.load(Ordering::SeqCst) > 0 && Instant::now() < until {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    });
    served.map_err(|e| Failure::Other(format!("the server failed: {e}")))?;
    if crashed {
        return Err(Failure::Other("the crane's thread failed".into()));
    }
    outln!("crane serve: stopped");
    Ok(())
}

/// A fresh drive token: 128 random bits in hex.
fn token() -> Result<String, Failure> {
    let mut b = [0u8; 16];
    getrandom::fill(&mut b).map_err(|e| Failure::Other(format!("no randomness for the drive token: {e}")))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Equal, in time that does not depend on where they differ.
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The first message every page gets: what does not change while the server runs.
fn hello_of(live: &Live) -> serde_json::Value {
    let e = live.experiment();
    let d = &e.description;
    let w = d.workspace;
    let r = live::room(e);
    let range = |a: crane_model::params::Range| [a.min, a.max];
    json!({
        "type": "hello",
        "experiment": e.name,
        "method": e.method_name(),
        "ts_s": d.ts,
        "workspace_m": { "x": range(w.x), "y": range(w.y), "l": range(w.l) },
        "room_m": { "x": range(r.x), "y": range(r.y), "l": range(r.l) },
        "limits": { "v_max": d.limits.v_max, "a_max": d.limits.a_max, "v_hoist_max": d.limits.v_hoist_max, "a_hoist_max": d.limits.a_hoist_max },
        "command_unit": d.crane.command_units(),
        "command_limit": d.command_limit,
        "shaped": crane_methods::manual_shaping(e.method).ok().flatten().is_some(),
        "stick_hold_s": live::STICK_HOLD_S,
        "version": env!("CARGO_PKG_VERSION"),
    })
}

/// The crane's thread: one sample per `Ts` of the wall clock, the pages' requests between
/// samples, the state to the pages every [`PUBLISH_S`]. Behind by more than a quarter second
/// (a machine too busy), it starts its clock again rather than run fast to catch up.
fn crane_loop(
    mut live: Live,
    jobs: mpsc::Receiver<Job>,
    state: tokio::sync::watch::Sender<Arc<String>>,
    shared: &Shared,
) {
    let ts = live.ts();
    let every = ((PUBLISH_S / ts).round() as u64).max(1);
    let mut epoch = Instant::now();
    let mut n = 0u64;
    let mut restarts = 0u64;
    while !shared.stop.load(Ordering::SeqCst) && !crate::interrupted() {
        let due = epoch + Duration::from_secs_f64(n as f64 * ts);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else if now - due > Duration::from_millis(250) {
            epoch = now;
            n = 0;
            restarts += 1;
        }
        while let Ok(job) = jobs.try_recv() {
            let r = live.request(job.request);
            match (&job.request, &r) {
                (Request::Stick(_), _) => {}
                (_, Ok(text)) => errln!("t = {:>8.2} s  page {}: {text}", live.t(), job.page),
                (_, Err(why)) => errln!("t = {:>8.2} s  page {}: refused: {why}", live.t(), job.page),
            }
            let _ = job.reply.send(r);
        }
        let (_, before) = live.events();
        if let Err(e) = live.step() {
            errln!(
                "t = {:>8.2} s  the simulated crane cannot go on ({e}): reset to the file's start",
                live.t()
            );
            match live.request(Request::Reset) {
                Ok(_) => {}
                Err(why) => {
                    errln!("cannot reset: {why}");
                    shared.stop.store(true, Ordering::SeqCst);
                    break;
                }
            }
        }
        let (events, after) = live.events();
        let new = (after - before).min(events.len() as u64) as usize;
        for (t, kind, text) in &events[events.len() - new..] {
            errln!("t = {t:>8.2} s  {kind}: {text}");
        }
        n += 1;
        if n.is_multiple_of(every) {
            let mut s = live.snapshot();
            s["watchers"] = json!(shared.watchers.load(Ordering::SeqCst));
            s["driven"] = json!(shared.driver().is_some());
            s["clock_restarts"] = json!(restarts);
            state.send_replace(Arc::new(s.to_string()));
        }
    }
}

/// Every route behind one host check ([`host_refused`]).
fn router(shared: Arc<Shared>) -> Router {
    let file = |body: &'static str, kind: &'static str| move || async move { page_response(body, kind) };
    Router::new()
        .route("/", get(file(HTML, "text/html; charset=utf-8")))
        .route("/serve.js", get(file(JS, "text/javascript; charset=utf-8")))
        .route("/serve.css", get(file(CSS, "text/css; charset=utf-8")))
        .route("/uplot.js", get(uplot))
        .route("/uplot.css", get(file(crate::view::UPLOT_CSS, "text/css; charset=utf-8")))
        .route("/three.js", get(three))
        .route("/state", get(state_json))
        .route("/ws", get(ws_upgrade))
        .route_layer(axum::middleware::from_fn_with_state(shared.clone(), check_host))
        .with_state(shared)
}

async fn check_host(
    State(sh): State<Arc<Shared>>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    match host_refused(&sh, request.headers()) {
        Some(refused) => refused,
        None => next.run(request).await,
    }
}

fn page_response(body: impl Into<axum::body::Body>, kind: &'static str) -> Response {
    let mut r = Response::new(body.into());
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(kind));
    h.insert(header::CONTENT_SECURITY_POLICY, HeaderValue::from_static(CSP));
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    h.insert(header::REFERRER_POLICY, HeaderValue::from_static("no-referrer"));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

/// three.js as one classic script, with its licence.
async fn three() -> Response {
    match crate::view::three_script() {
        Ok(s) => page_response(s, "text/javascript; charset=utf-8"),
        Err(_) => (StatusCode::INTERNAL_SERVER_ERROR, "three.js is not in this build").into_response(),
    }
}

async fn uplot() -> Response {
    page_response(crate::view::uplot_script(), "text/javascript; charset=utf-8")
}

async fn state_json(State(sh): State<Arc<Shared>>) -> Response {
    let s = sh.state.borrow().clone();
    page_response(s.as_str().to_owned(), "application/json")
}

/// On loopback, a request must name a loopback host (`127.0.0.1`, `[::1]`, `localhost`): a page
/// of another site whose name was made to point here (DNS rebinding) is refused.
fn host_refused(sh: &Shared, headers: &HeaderMap) -> Option<Response> {
    if !sh.loopback {
        return None;
    }
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok()).unwrap_or("");
    let name = match host.strip_prefix('[') {
        Some(rest) => rest.split(']').next().unwrap_or(""),
        None => host.rsplit_once(':').map_or(host, |(n, _)| n),
    };
    let ok = name == "localhost" || name.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback());
    (!ok).then(|| {
        (StatusCode::FORBIDDEN, format!("host `{host}` is not this loopback server\n")).into_response()
    })
}

/// The WebSocket, for a page of this server's own origin (or a client that names none).
async fn ws_upgrade(ws: WebSocketUpgrade, State(sh): State<Arc<Shared>>, headers: HeaderMap) -> Response {
    if let Some(origin) = headers.get(header::ORIGIN) {
        let host = headers.get(header::HOST).and_then(|h| h.to_str().ok()).unwrap_or("");
        let own = format!("http://{host}");
        if origin.to_str().ok() != Some(own.as_str()) {
            return (StatusCode::FORBIDDEN, "a page of another origin may not connect\n").into_response();
        }
    }
    ws.max_message_size(MAX_MESSAGE).max_frame_size(MAX_MESSAGE).on_upgrade(move |socket| page(socket, sh))
}

async fn close(socket: &mut WebSocket, code: u16, reason: &str) {
    // A close frame's reason is at most 123 bytes.
    let mut reason = reason.to_string();
    while reason.len() > 120 {
        reason.pop();
    }
    let _ = socket.send(Message::Close(Some(CloseFrame { code, reason: reason.into() }))).await;
}

async fn send_json(socket: &mut WebSocket, v: serde_json::Value) -> bool {
    socket.send(Message::Text(v.to_string().into())).await.is_ok()
}

/// One page's connection, until it closes or the server stops.
async fn page(mut socket: WebSocket, sh: Arc<Shared>) {
    let id = sh.next_page.fetch_add(1, Ordering::SeqCst);
    sh.watchers.fetch_add(1, Ordering::SeqCst);
    errln!("page {id} connected (watching)");
    let mut hello = sh.hello.clone();
    hello["page"] = json!(id);
    hello["role"] = json!("watch");
    let mut state = sh.state.clone();
    let mut driving = false;
    let why: String = if !send_json(&mut socket, hello).await {
        "gone before its first message".into()
    } else {
        loop {
            tokio::select! {
                changed = state.changed() => {
                    if changed.is_err() || sh.stop.load(Ordering::SeqCst) {
                        close(&mut socket, 1001, "the server is stopping").await;
                        break "the server stopped".into();
                    }
                    let s = state.borrow_and_update().clone();
                    if socket.send(Message::Text(s.as_str().into())).await.is_err() {
                        break "gone".into();
                    }
                }
                msg = socket.recv() => match msg {
                    None | Some(Ok(Message::Close(_))) => break "closed by the page".into(),
                    Some(Ok(Message::Ping(_) | Message::Pong(_))) => {}
                    Some(Ok(Message::Binary(_))) => {
                        close(&mut socket, 1003, "binary messages are not spoken here: send JSON text").await;
                        break "closed: a binary message".into();
                    }
                    Some(Ok(Message::Text(text))) => match message::parse(text.as_str()) {
                        Err(why) => {
                            close(&mut socket, 1008, &format!("malformed message: {why}")).await;
                            break format!("closed: malformed message ({why})");
                        }
                        Ok(m) => {
                            if !answer(&mut socket, &sh, id, &mut driving, m).await {
                                break "gone".into();
                            }
                        }
                    },
                    Some(Err(e)) => {
                        let (code, what) = if too_big(&e) {
                            (1009, format!("message over {MAX_MESSAGE} bytes"))
                        } else {
                            (1002, format!("protocol error: {e}"))
                        };
                        close(&mut socket, code, &what).await;
                        break format!("closed: {what}");
                    }
                },
            }
        }
    };
    if driving {
        release_seat(&sh, id);
    }
    sh.watchers.fetch_sub(1, Ordering::SeqCst);
    errln!("page {id} left ({why})");
}

/// An oversized message or frame, as the WebSocket library reports it.
fn too_big(e: &axum::Error) -> bool {
    use std::error::Error as _;
    let mut source: Option<&(dyn std::error::Error + 'static)> = e.source();
    while let Some(s) = source {
        if let Some(t) = s.downcast_ref::<tungstenite::Error>() {
            return matches!(t, tungstenite::Error::Capacity(_));
        }
        source = s.source();
    }
    false
}

/// The seat is free again, and the stick released (a driver that leaves lets the crane brake).
fn release_seat(sh: &Shared, id: u64) {
    let mut seat = sh.seat.lock().unwrap_or_else(|p| p.into_inner());
    if *seat == Some(id) {
        *seat = None;
        let (reply, _) = tokio::sync::oneshot::channel();
        let _ = sh.jobs.send(Job { request: Request::Stick([0.0; 3]), page: id, reply });
    }
}

/// Answers one well-formed message; false when the page is gone.
async fn answer(socket: &mut WebSocket, sh: &Shared, id: u64, driving: &mut bool, m: ClientMessage) -> bool {
    match m {
        ClientMessage::Drive { token } => {
            let (role, why) = if !same_secret(&token, &sh.token) {
                ("watch", Some("wrong token: driving needs the token crane serve printed".to_string()))
            } else {
                let mut seat = sh.seat.lock().unwrap_or_else(|p| p.into_inner());
                match *seat {
                    Some(other) if other != id => {
                        ("watch", Some(format!("page {other} drives; one page drives at a time")))
                    }
                    _ => {
                        *seat = Some(id);
                        *driving = true;
                        ("drive", None)
                    }
                }
            };
            errln!("page {id}: {}", if role == "drive" { "drives" } else { "watches (drive refused)" });
            send_json(socket, json!({ "type": "role", "role": role, "why": why })).await
        }
        ClientMessage::Release => {
            if *driving {
                release_seat(sh, id);
                *driving = false;
                errln!("page {id}: gave up driving");
            }
            send_json(socket, json!({ "type": "role", "role": "watch", "why": "you gave up driving" })).await
        }
        ClientMessage::Request(request) => {
            if !*driving {
                return send_json(
                    socket,
                    json!({ "type": "error", "text": "this page watches: driving needs the token crane serve printed (its drive address)" }),
                )
                .await;
            }
            let (reply, answer) = tokio::sync::oneshot::channel();
            if sh.jobs.send(Job { request, page: id, reply }).is_err() {
                return send_json(socket, json!({ "type": "error", "text": "the crane has stopped" })).await;
            }
            match answer.await {
                Ok(Ok(text)) if text.is_empty() => true,
                Ok(Ok(text)) => send_json(socket, json!({ "type": "status", "text": text })).await,
                Ok(Err(why)) => send_json(socket, json!({ "type": "error", "text": why })).await,
                Err(_) => {
                    send_json(socket, json!({ "type": "error", "text": "the crane has stopped" })).await
                }
            }
        }
    }
}

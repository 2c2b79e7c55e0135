//! `crane serve` over its own network: the binary started on a free loopback port, spoken to by a
//! WebSocket client (tungstenite) and plain HTTP, as a page or a script would. Who may drive (the
//! token, one driver at a time, the seat freed when the driver leaves), what a malformed,
//! binary or oversized message does (that connection closed, the others go on), the origin and
//! host checks, the page's headers, and the command line's refusals. The page itself in a real
//! browser: `tools/serve_check.py`.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

const FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../experiments/operator.toml");

struct Server {
    child: Child,
    addr: String,
    token: String,
    stderr: std::sync::mpsc::Receiver<String>,
}

impl Server {
    fn start(extra: &[&str]) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_crane"))
            .args(["serve", FILE, "--listen", "127.0.0.1:0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("crane serve starts");
        let mut out = BufReader::new(child.stdout.take().expect("stdout"));
        let (mut addr, mut token) = (String::new(), String::new());
        for _ in 0..6 {
            let mut line = String::new();
            if out.read_line(&mut line).unwrap_or(0) == 0 {
                break;
            }
            if let Some(rest) = line.trim().strip_prefix("watch: http://") {
                addr = rest.trim_end_matches('/').to_string();
            }
            if let Some((_, t)) = line.trim().split_once("#token=") {
                token = t.to_string();
            }
            if line.starts_with("Ctrl-C") {
                break;
            }
        }
        assert!(!addr.is_empty() && token.len() == 32, "crane serve printed no address and token");
        std::thread::spawn(move || for _ in out.lines() {});
        let err = BufReader::new(child.stderr.take().expect("stderr"));
        let (tx, stderr) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in err.lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Server { child, addr, token, stderr }
    }

    fn connect(&self, origin: Option<&str>) -> Result<WebSocket<TcpStream>, tungstenite::Error> {
        let mut req = format!("ws://{}/ws", self.addr).into_client_request()?;
        if let Some(o) = origin {
            req.headers_mut().insert("Origin", o.parse().expect("header"));
        }
        let stream = TcpStream::connect(&self.addr)?;
        stream.set_read_timeout(Some(Duration::from_secs(5)))?;
        let (ws, _) = tungstenite::client(req, stream).map_err(|e| match e {
            tungstenite::HandshakeError::Failure(e) => e,
            tungstenite::HandshakeError::Interrupted(_) => tungstenite::Error::ConnectionClosed,
        })?;
        Ok(ws)
    }

    /// A page: connected, its first message (the hello) read.
    fn page(&self) -> (WebSocket<TcpStream>, Value) {
        let mut ws = self.connect(None).expect("the WebSocket opens");
        let hello = next_of(&mut ws, "hello");
        (ws, hello)
    }

    /// A page that drives: connected, the token presented, the seat taken.
    fn driver(&self) -> (WebSocket<TcpStream>, Value) {
        let (mut ws, hello) = self.page();
        send(&mut ws, json!({"type": "drive", "token": self.token}));
        assert_eq!(next_of(&mut ws, "role")["role"], "drive");
        (ws, hello)
    }

    /// `GET path` with `host` as the Host header: the status and the body.
    fn get(&self, path: &str, host: Option<&str>) -> (u16, String, String) {
        let mut s = TcpStream::connect(&self.addr).expect("connects");
        s.set_read_timeout(Some(Duration::from_secs(5))).expect("timeout");
        let host = host.unwrap_or(&self.addr);
        write!(s, "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").expect("sends");
        let mut r = String::new();
        s.read_to_string(&mut r).expect("reads");
        let (head, body) = r.split_once("\r\n\r\n").unwrap_or((&r, ""));
        let status = head.split(' ').nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
        (status, head.to_ascii_lowercase(), body.to_string())
    }

    fn state(&self) -> Value {
        let (status, _, body) = self.get("/state", None);
        assert_eq!(status, 200);
        serde_json::from_str(&body).expect("/state is JSON")
    }

    /// Waits for a line of standard error holding `what`.
    fn said(&self, what: &str) -> bool {
        let end = Instant::now() + Duration::from_secs(5);
        while Instant::now() < end {
            if let Ok(line) = self.stderr.recv_timeout(Duration::from_millis(100)) {
                if line.contains(what) {
                    return true;
                }
            }
        }
        false
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The next message of `kind`, skipping the states in between.
fn next_of(ws: &mut WebSocket<TcpStream>, kind: &str) -> Value {
    let end = Instant::now() + Duration::from_secs(5);
    while Instant::now() < end {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: Value = serde_json::from_str(t.as_str()).expect("the server sends JSON");
                if v["type"] == kind {
                    return v;
                }
            }
            Ok(_) => {}
            Err(e) => panic!("waiting for `{kind}`: {e}"),
        }
    }
    panic!("no `{kind}` message in 5 s")
}

/// The first state at or after the server's time now (the states queued before it skipped).
fn fresh_state(ws: &mut WebSocket<TcpStream>, s: &Server) -> Value {
    let now = s.state()["t"].as_f64().expect("t");
    loop {
        let v = next_of(ws, "state");
        if v["t"].as_f64().is_some_and(|t| t >= now) {
            return v;
        }
    }
}

fn send(ws: &mut WebSocket<TcpStream>, v: Value) {
    ws.send(Message::Text(v.to_string().into())).expect("sends");
}

/// The close code the server ends `ws` with.
fn closed_with(ws: &mut WebSocket<TcpStream>) -> Option<CloseCode> {
    let end = Instant::now() + Duration::from_secs(5);
    while Instant::now() < end {
        match ws.read() {
            Ok(Message::Close(f)) => return f.map(|f| f.code),
            Ok(_) => {}
            Err(_) => return None,
        }
    }
    None
}

fn x_of(state: &Value) -> f64 {
    state["trolley"][0].as_f64().expect("trolley x")
}

#[test]
fn only_the_token_drives_and_one_page_at_a_time() {
    let s = Server::start(&[]);
    let (mut a, hello) = s.page();
    assert_eq!(hello["role"], "watch");
    assert_eq!(hello["method"], "zvd-damped");
    let x0 = x_of(&s.state());
    // A watcher's stick is refused and moves nothing.
    send(&mut a, json!({"type": "stick", "stick": [1, 0, 0]}));
    let e = next_of(&mut a, "error");
    assert!(e["text"].as_str().is_some_and(|t| t.contains("this page watches")), "{e}");
    send(&mut a, json!({"type": "drive", "token": "0".repeat(32)}));
    let r = next_of(&mut a, "role");
    assert_eq!(r["role"], "watch", "{r}");
    assert!(r["why"].as_str().is_some_and(|w| w.contains("wrong token")), "{r}");
    std::thread::sleep(Duration::from_millis(300));
    assert!((x_of(&s.state()) - x0).abs() < 1e-4, "a watcher moved the crane");
    // With the token it drives; a second page with the token watches.
    send(&mut a, json!({"type": "drive", "token": s.token}));
    assert_eq!(next_of(&mut a, "role")["role"], "drive");
    let (mut b, _) = s.page();
    send(&mut b, json!({"type": "drive", "token": s.token}));
    let r = next_of(&mut b, "role");
    assert_eq!(r["role"], "watch", "{r}");
    assert!(r["why"].as_str().is_some_and(|w| w.contains("drives; one page drives at a time")), "{r}");
    // The driver's stick moves the trolley; the watcher sees it move.
    for _ in 0..20 {
        send(&mut a, json!({"type": "stick", "stick": [1, 0, 0]}));
        std::thread::sleep(Duration::from_millis(100));
    }
    send(&mut a, json!({"type": "stick", "stick": [0, 0, 0]}));
    let seen = fresh_state(&mut b, &s);
    assert!(x_of(&seen) > x0 + 0.05, "2 s of full stick: x from {x0:.4} to {:.4} m", x_of(&seen));
    assert_eq!(seen["driven"], true);
    assert_eq!(seen["watchers"], 2);
    // The driver leaves: the seat is free, the second page drives.
    drop(a);
    assert!(s.said("left"), "no word of the driver leaving");
    std::thread::sleep(Duration::from_millis(200));
    send(&mut b, json!({"type": "drive", "token": s.token}));
    assert_eq!(next_of(&mut b, "role")["role"], "drive");
}

#[test]
fn a_bad_message_closes_its_own_connection_and_nothing_else() {
    let s = Server::start(&[]);
    let (mut good, _) = s.driver();
    for (what, msg, code) in [
        ("not JSON", Message::Text("{\"type\":".into()), CloseCode::Policy),
        ("an unknown type", Message::Text(r#"{"type":"fly"}"#.into()), CloseCode::Policy),
        (
            "a stick of two numbers",
            Message::Text(r#"{"type":"stick","stick":[1,0]}"#.into()),
            CloseCode::Policy,
        ),
        ("binary", Message::Binary(vec![1u8, 2, 3].into()), CloseCode::Unsupported),
        ("5000 bytes", Message::Text("x".repeat(5000).into()), CloseCode::Size),
    ] {
        let (mut bad, _) = s.page();
        bad.send(msg).expect("sends");
        assert_eq!(closed_with(&mut bad), Some(code), "{what}");
        // The other page still streams and still drives.
        let before = next_of(&mut good, "state")["t"].as_f64().unwrap_or(-1.0);
        let after = next_of(&mut good, "state")["t"].as_f64().unwrap_or(-1.0);
        assert!(after > before, "{what}: the good page's stream stopped");
    }
    // An out-of-range stick is well formed: refused with a message, the connection stays.
    send(&mut good, json!({"type": "stick", "stick": [2, 0, 0]}));
    let e = next_of(&mut good, "error");
    assert!(e["text"].as_str().is_some_and(|t| t.contains("out of range")), "{e}");
    assert_eq!(next_of(&mut good, "state")["type"], "state");
    let (status, _, _) = s.get("/state", None);
    assert_eq!(status, 200, "the server goes on");
}

#[test]
fn pages_of_other_origins_and_hosts_are_refused_and_the_page_has_a_strict_policy() {
    let s = Server::start(&[]);
    match s.connect(Some("http://evil.example")) {
        Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 403),
        Err(e) => panic!("a cross-origin WebSocket failed otherwise: {e}"),
        Ok(_) => panic!("a page of another origin connected"),
    }
    let own = format!("http://{}", s.addr);
    assert!(s.connect(Some(&own)).is_ok(), "the server's own origin is refused");
    let (status, _, _) = s.get("/", Some("evil.example"));
    assert_eq!(status, 403, "a rebinding host is served");
    let (status, head, body) = s.get("/", None);
    assert_eq!(status, 200);
    for h in
        ["content-security-policy: default-src 'none'; script-src 'self';", "x-content-type-options: nosniff"]
    {
        assert!(head.contains(h), "no `{h}` in\n{head}");
    }
    assert!(!head.contains("unsafe-inline") && !body.contains("<script>"), "inline code on the page");
    for path in ["/serve.js", "/three.js", "/uplot.js", "/serve.css", "/uplot.css"] {
        let (status, _, body) = s.get(path, None);
        assert!(status == 200 && body.len() > 1000, "{path}: {status}, {} bytes", body.len());
    }
    let (_, _, three) = s.get("/three.js", None);
    assert!(three.contains("The MIT License"), "three.js without its licence");
}

#[test]
fn a_target_moves_the_crane_there_and_the_stick_takes_over() {
    let s = Server::start(&[]);
    let (mut a, hello) = s.driver();
    let room = &hello["room_m"];
    let outside = room["x"][1].as_f64().unwrap_or(0.0) + 0.05;
    send(&mut a, json!({"type": "target", "to": [outside, 0.2]}));
    let e = next_of(&mut a, "error");
    assert!(e["text"].as_str().is_some_and(|t| t.contains("outside the operator's room")), "{e}");
    std::thread::sleep(Duration::from_millis(600));
    send(&mut a, json!({"type": "target", "to": [0.45, 0.25]}));
    let st = next_of(&mut a, "status");
    assert!(st["text"].as_str().is_some_and(|t| t.starts_with("moving to")), "{st}");
    let end = Instant::now() + Duration::from_secs(20);
    let mut last = Value::Null;
    while Instant::now() < end {
        last = next_of(&mut a, "state");
        if last["mode"] == "manual" {
            break;
        }
        assert_eq!(last["target"], json!([0.45, 0.25]));
    }
    assert_eq!(last["mode"], "manual", "the move did not end: {last}");
    let off = (x_of(&last) - 0.45).abs().max((last["trolley"][1].as_f64().unwrap_or(0.0) - 0.25).abs());
    assert!(off < 2e-3, "ended {off:.4} m off the target");
    assert!(last["fault"].is_null(), "{last}");
}

#[test]
fn the_command_line_refuses_what_it_cannot_serve() {
    let run =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_crane")).args(args).output().expect("crane runs");
    let o = run(&["serve", FILE, "--listen", "0.0.0.0:0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("not a loopback address") && err.contains("--public"), "{err}");
    let o = run(&["serve", FILE, "--method", "mpc", "--listen", "127.0.0.1:0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no manual mode"), "{err}");
    let dir = tempfile::tempdir().expect("a scratch directory");
    let open = dir.path().join("open.toml");
    std::fs::write(&open, "[open_loop]\nschedule = [[0.0, 1.0, 0.0, 0.0]]\n").expect("writes");
    let o = run(&["serve", open.to_str().unwrap_or_default(), "--listen", "127.0.0.1:0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("[open_loop]") && err.contains("no controller"), "{err}");
}

#[test]
fn ctrl_c_says_goodbye_to_the_pages_and_ends_cleanly() {
    let mut s = Server::start(&[]);
    let (mut a, _) = s.page();
    let pid = s.child.id().to_string();
    let killed = Command::new("kill").args(["-INT", &pid]).status().expect("kill runs");
    assert!(killed.success());
    assert_eq!(closed_with(&mut a), Some(CloseCode::Away), "the page was not told the server stops");
    let end = Instant::now() + Duration::from_secs(5);
    let code = loop {
        if let Some(st) = s.child.try_wait().expect("waits") {
            break st.code();
        }
        assert!(Instant::now() < end, "crane serve did not end on SIGINT");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(code, Some(0));
}

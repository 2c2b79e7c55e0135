//! Both ends of the link on loopback (`crane serve-plant` and `crane control`, docs/protocol.md),
//! in real time: a round trip against the offline run, each end killed in turn, a relay that
//! drops and delays frames, a flood of foreign and malformed frames. Ports are chosen free (port
//! 0), every process is killed at the end of its test, and every wait is bounded.
//!
//! Each test runs a 12 s round trip (or less) in real time; they run side by side.
//! `CRANE_LINK_FULL=1` adds the paper's whole fast experiment (54 s) under the recommended
//! method (`.ci/run` sets it).

mod common;

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{crane, read_json, scratch};

/// A round trip of the fast preset with 1 s dwells (12 s), under `zvd-damped`.
fn short(dir: &Path) -> PathBuf {
    let p = dir.join("short.toml");
    std::fs::write(
        &p,
        "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 1.0\n\n[controller]\nmethod = \"zvd-damped\"\n",
    )
    .unwrap();
    p
}

/// A child process killed when dropped (a failed assertion leaves nothing running).
struct Proc(Option<Child>);

impl Proc {
    fn child(&mut self) -> &mut Child {
        self.0.as_mut().unwrap()
    }
    /// Waits at most `limit` for the exit; kills it past that and panics.
    fn wait(mut self, limit: Duration) -> Output {
        let start = Instant::now();
        while self.child().try_wait().unwrap().is_none() {
            if start.elapsed() > limit {
                let _ = self.child().kill();
                panic!("the process did not end within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.0.take().unwrap().wait_with_output().unwrap()
    }
    fn signal(&mut self, sig: &str) {
        let id = self.child().id().to_string();
        assert!(Command::new("kill").args([&format!("-{sig}"), &id]).status().unwrap().success());
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// `crane serve-plant FILE --listen 127.0.0.1:0 --out plant EXTRA…` in `dir`, and the address it
/// printed.
fn serve_plant(dir: &Path, file: &Path, extra: &[&str]) -> (Proc, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_crane"))
        .args([
            "serve-plant",
            file.to_str().unwrap(),
            "--listen",
            "127.0.0.1:0",
            "--out",
            "plant",
            "--wait",
            "30",
        ])
        .args(extra)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap()).read_line(&mut line).unwrap();
    let addr = line
        .split_whitespace()
        .find_map(|w| w.trim_end_matches(',').parse::<SocketAddr>().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    (Proc(Some(child)), addr)
}

/// `crane control FILE --connect ADDR --out ctl EXTRA…` in `dir`, started.
fn control(dir: &Path, file: &Path, addr: SocketAddr, extra: &[&str]) -> Proc {
    let child = Command::new(env!("CARGO_BIN_EXE_crane"))
        .args(["control", file.to_str().unwrap(), "--connect", &addr.to_string(), "--out", "ctl"])
        .args(extra)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    Proc(Some(child))
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// Every move within `tol_mm` on x, y and l, every move arrived.
fn assert_moves_within(m: &serde_json::Value, tol_mm: f64) {
    assert_eq!(m["outcome"], "completed", "{m}");
    assert_eq!(m["moves_arrived"], m["moves_planned"]);
    for axis in ["x", "y", "l"] {
        let e = num(&m["final_error_mm"][axis]);
        assert!(e.abs() <= tol_mm, "final error {axis} {e} mm");
    }
}

#[test]
fn a_round_trip_over_the_link_is_the_offline_run() {
    let dir = scratch("link", "round-trip");
    let file = short(&dir);
    let (plant, addr) = serve_plant(&dir, &file, &[]);
    let ctl = control(&dir, &file, addr, &[]).wait(Duration::from_secs(60));
    assert!(ctl.status.success(), "{}", text(&ctl));
    let served = plant.wait(Duration::from_secs(10));
    assert!(served.status.success(), "{}", text(&served));
    assert!(text(&served).contains("the controller ended the session"), "{}", text(&served));

    let m = read_json(&dir.join("ctl/metrics.json"));
    assert_moves_within(&m, 1.0);
    let offline = crane(&["run", file.to_str().unwrap(), "--out", "offline"], &dir);
    assert!(offline.status.success());
    let off = read_json(&dir.join("offline/metrics.json"));
    let link = read_json(&dir.join("ctl/link.json"));
    let plant = read_json(&dir.join("plant/serve.json"));
    let lost = link["frames"]["samples_lost"].as_u64().unwrap();
    let late = plant["frames"]["commands_late"].as_u64().unwrap();
    assert_eq!(plant["frames"]["watchdog_samples"], 0, "{plant}");
    let swing = |m: &serde_json::Value| num(&m["max_swing_deg"]["x"]).max(num(&m["max_swing_deg"]["y"]));
    if lost == 0 && late == 0 {
        // Every sample on time: the loop saw what the offline loop saw, in the same order, and
        // its log is the offline log to the last bit, but for the timing columns a real-time
        // log ends with.
        let log = |d: &str| std::fs::read_to_string(dir.join(d).join("log.csv")).unwrap();
        let (ctl, offline) = (log("ctl"), log("offline"));
        assert_eq!(ctl.lines().count(), offline.lines().count());
        for (i, (a, b)) in ctl.lines().zip(offline.lines()).enumerate() {
            let a: Vec<&str> = a.split(',').collect();
            assert_eq!(a.len(), b.split(',').count() + 3, "line {i}");
            assert_eq!(a[..a.len() - 3].join(","), b, "line {}", i + 1);
        }
        assert!(ctl.lines().next().unwrap().ends_with(",jitter_us,compute_us,deadline_miss"));
        for (key, value) in m.as_object().unwrap() {
            // The load's end: the link's last frame is the last sample's state, the offline end
            // the state one sample later. Timing: only a real-time run has it.
            if !["load_final_m", "settled_load_error_mm", "timing"].contains(&key.as_str()) {
                assert_eq!(value, &off[key], "{key}");
            }
        }
        assert!(m["timing"]["jitter_us"]["p99"].as_f64().is_some(), "{}", m["timing"]);
    } else {
        // A busy machine lost samples: the stack rode them out, as the supervisor allows.
        assert!((swing(&m) - swing(&off)).abs() < 0.1, "max swing {} vs offline {}", swing(&m), swing(&off));
    }
    assert_eq!(plant["end"], "bye");
    assert_eq!(plant["frames"]["dropped_foreign"], 0);
}

#[test]
fn a_crane_that_knows_no_truth_is_scored_by_its_encoders() {
    let dir = scratch("link", "no-truth");
    let file = short(&dir);
    let (plant, addr) = serve_plant(&dir, &file, &["--no-truth"]);
    let ctl = control(&dir, &file, addr, &[]).wait(Duration::from_secs(60));
    assert!(ctl.status.success(), "{}", text(&ctl));
    assert!(plant.wait(Duration::from_secs(10)).status.success());
    let m = read_json(&dir.join("ctl/metrics.json"));
    // As on a rig: the moves arrive and are scored by the encoders' readings.
    assert_moves_within(&m, 1.0);
    let x = common::column(&dir.join("ctl/log.csv"), "x");
    assert!(x.iter().all(|v| v.is_nan()), "no true state in the log");
    let off = crane(&["run", file.to_str().unwrap(), "--out", "offline"], &dir);
    assert!(off.status.success());
    let off = read_json(&dir.join("offline/metrics.json"));
    // The encoders' reading against the truth: within a count or two (0.1 mm on the lab rig).
    for axis in ["x", "y", "l"] {
        let (a, b) = (num(&m["final_error_mm"][axis]), num(&off["final_error_mm"][axis]));
        assert!((a - b).abs() < 0.2, "{axis}: {a} mm by the encoders, {b} mm true");
    }
}

#[test]
fn killing_the_controller_trips_the_watchdog_within_three_samples() {
    let dir = scratch("link", "kill-control");
    let file = short(&dir);
    let (plant, addr) = serve_plant(&dir, &file, &["--linger", "0.5"]);
    let mut ctl = control(&dir, &file, addr, &[]);
    // Mid-move: the first move runs from 0 to 5 s.
    std::thread::sleep(Duration::from_millis(2500));
    ctl.signal("KILL");
    let served = plant.wait(Duration::from_secs(20));
    assert_eq!(served.status.code(), Some(3), "{}", text(&served));
    let out = text(&served);
    let line =
        out.lines().find(|l| l.contains("watchdog")).unwrap_or_else(|| panic!("no watchdog line: {out}"));
    assert!(line.contains("motors off"), "{line}");
    let s = read_json(&dir.join("plant/serve.json"));
    assert_eq!(s["end"], "watchdog");
    let trips = s["watchdog_trips_s"].as_array().unwrap();
    assert_eq!(trips.len(), 1, "{s}");
    let trip = num(&trips[0]);
    assert!(trip > 1.0 && trip < 4.0, "tripped at {trip} s");
    // The events say when the last command came: the trip is 3 samples later, no more.
    let events = std::fs::read_to_string(dir.join("plant/events.csv")).unwrap();
    let ev = events.lines().find(|l| l.contains(",watchdog,")).unwrap();
    let since: f64 =
        ev.split("since sample ").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    assert!(
        (trip - (since + 3.0) * 0.01).abs() < 1e-9,
        "trip {trip} s, last command at sample {since}: {ev}"
    );
}

#[test]
fn killing_the_crane_stops_the_controller_on_a_lost_link() {
    let dir = scratch("link", "kill-plant");
    let file = short(&dir);
    let (mut plant, addr) = serve_plant(&dir, &file, &[]);
    let ctl = control(&dir, &file, addr, &[]);
    std::thread::sleep(Duration::from_millis(2500));
    plant.signal("KILL");
    let out = ctl.wait(Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(4), "{}", text(&out));
    assert!(text(&out).contains("link to the crane"), "{}", text(&out));
    let m = read_json(&dir.join("ctl/metrics.json"));
    assert_eq!(m["fault"]["kind"], "lost", "{m}");
    let detected = num(&m["fault"]["detected_at_s"]);
    let events = std::fs::read_to_string(dir.join("ctl/events.csv")).unwrap();
    let ev = events.lines().find(|l| l.contains(",frames_lost,")).unwrap_or_else(|| panic!("{events}"));
    let last: f64 = ev.split("t = ").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    // The supervisor's lost_time (0.1 s) after the last frame, within a sample.
    assert!(detected - last <= 0.1 + 0.0101 && detected > last, "last frame {last} s, detected {detected} s");
    assert!(events.contains(",link_lost,"), "{events}");
}

#[test]
fn ctrl_c_stops_the_crane_then_ends_the_session() {
    let dir = scratch("link", "ctrl-c");
    let file = short(&dir);
    let (plant, addr) = serve_plant(&dir, &file, &[]);
    let mut ctl = control(&dir, &file, addr, &[]);
    std::thread::sleep(Duration::from_millis(2500));
    ctl.signal("INT");
    let out = ctl.wait(Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    assert!(text(&out).contains("stopped on request"), "{}", text(&out));
    let served = plant.wait(Duration::from_secs(10));
    assert!(served.status.success(), "{}", text(&served));
    assert_eq!(read_json(&dir.join("plant/serve.json"))["end"], "bye");
    let m = read_json(&dir.join("ctl/metrics.json"));
    assert_eq!(m["outcome"], "stopped", "{m}");
    assert_eq!(m["fault"]["kind"], "stop_requested");
    let stopped = num(&m["fault"]["stopped_at_s"]);
    assert!(stopped.is_finite(), "{m}");
    // The true state at the end, from the crane's frames: at rest.
    for v in ["vx", "vy", "vl"] {
        let col = common::column(&dir.join("ctl/log.csv"), v);
        assert!(col.last().unwrap().abs() < 2e-3, "{v} = {} at the end", col.last().unwrap());
    }
    let t = common::column(&dir.join("ctl/log.csv"), "t");
    assert!(*t.last().unwrap() >= stopped + 2.9, "the hold is shown");
}

/// The resident memory of process `pid` [KiB].
fn rss_kib(pid: u32) -> i64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// A tiny deterministic generator for the relay.
struct XorShift(u64);

impl XorShift {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Between the controller and the crane: drops `drop` of the datagrams each way and delays
/// `delay` of them by one sample (10 ms), until `until`.
fn relay(
    to_plant: SocketAddr,
    drop: f64,
    delay: f64,
    seed: u64,
    until: Instant,
) -> (SocketAddr, std::thread::JoinHandle<[u64; 3]>) {
    let front = UdpSocket::bind("127.0.0.1:0").unwrap();
    let back = UdpSocket::bind("127.0.0.1:0").unwrap();
    back.connect(to_plant).unwrap();
    let addr = front.local_addr().unwrap();
    let h = std::thread::spawn(move || {
        let mut rng = XorShift(seed);
        let mut held: Vec<(Instant, bool, Vec<u8>)> = Vec::new();
        let mut ctl: Option<SocketAddr> = None;
        let mut counts = [0u64; 3]; // forwarded, dropped, delayed
        front.set_nonblocking(true).unwrap();
        back.set_nonblocking(true).unwrap();
        let mut buf = [0u8; 2048];
        while Instant::now() < until {
            let mut idle = true;
            for up in [false, true] {
                let got = if up {
                    back.recv(&mut buf).ok()
                } else {
                    front.recv_from(&mut buf).ok().map(|(n, from)| {
                        ctl = Some(from);
                        n
                    })
                };
                if let Some(n) = got {
                    idle = false;
                    let r = rng.uniform();
                    if r < drop {
                        counts[1] += 1;
                    } else if r < drop + delay {
                        counts[2] += 1;
                        held.push((Instant::now() + Duration::from_millis(10), up, buf[..n].to_vec()));
                    } else {
                        counts[0] += 1;
                        held.push((Instant::now(), up, buf[..n].to_vec()));
                    }
                }
            }
            let now = Instant::now();
            let (due, later): (Vec<_>, Vec<_>) = held.drain(..).partition(|(at, _, _)| *at <= now);
            held = later;
            for (_, up, bytes) in due {
                if up {
                    if let Some(c) = ctl {
                        let _ = front.send_to(&bytes, c);
                    }
                } else {
                    let _ = back.send(&bytes);
                }
            }
            if idle {
                std::thread::sleep(Duration::from_micros(100));
            }
        }
        counts
    });
    (addr, h)
}

#[test]
fn a_relay_that_drops_and_delays_frames_leaves_every_move_within_a_millimetre() {
    let dir = scratch("link", "relay");
    let file = short(&dir);
    let (plant, addr) = serve_plant(&dir, &file, &[]);
    let (front, h) = relay(addr, 0.05, 0.05, 0x5eed, Instant::now() + Duration::from_secs(40));
    let ctl = control(&dir, &file, front, &[]).wait(Duration::from_secs(40));
    assert!(ctl.status.success(), "{}", text(&ctl));
    let m = read_json(&dir.join("ctl/metrics.json"));
    assert_moves_within(&m, 1.0);
    let link = read_json(&dir.join("ctl/link.json"));
    let lost = link["frames"]["samples_lost"].as_u64().unwrap();
    // 5 % of measurement frames dropped, some commands delayed past their sample.
    assert!(lost > 20, "only {lost} samples lost: the relay did not drop");
    let served = plant.wait(Duration::from_secs(45));
    let counts = h.join().unwrap();
    assert!(counts[1] > 50 && counts[2] > 50, "relay {counts:?}");
    let s = read_json(&dir.join("plant/serve.json"));
    assert!(s["frames"]["commands_late"].as_u64().unwrap() > 0, "{s}");
    // The Bye may be dropped too (three are sent): then the watchdog ends the session.
    assert!(served.status.code() == Some(0) || s["end"] == "watchdog", "{}", text(&served));
}

#[test]
fn a_flood_of_foreign_and_malformed_frames_changes_nothing() {
    let dir = scratch("link", "flood");
    let file = short(&dir);
    let (plant, addr) = serve_plant(&dir, &file, &[]);
    let mut ctl = control(&dir, &file, addr, &[]);
    // The flood starts once the session is open (a Hello before the controller's would open
    // the session for the flooder: the first Hello wins).
    let mut line = String::new();
    BufReader::new(ctl.child().stdout.as_mut().unwrap()).read_line(&mut line).unwrap();
    assert!(line.contains("connected"), "{line}");
    let until = Instant::now() + Duration::from_secs(6);
    let plant_pid = plant.0.as_ref().unwrap().id();
    let flood = std::thread::spawn(move || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut rng = XorShift(7);
        let mut n = 0u64;
        // A valid Hello and commands of another session, and garbage of every size.
        let mut hello = vec![0u8; 128];
        for (i, w) in [1_129_464_142.0f64, 1.0, 1.0, 99.0, 0.0, 0.01].iter().enumerate() {
            hello[8 * i..8 * i + 8].copy_from_slice(&w.to_le_bytes());
        }
        let mut rss = Vec::new();
        let mut next_probe = Instant::now() + Duration::from_secs(1);
        while Instant::now() < until {
            if Instant::now() >= next_probe {
                rss.push(rss_kib(plant_pid));
                next_probe += Duration::from_secs(1);
            }
            let len = (rng.uniform() * 300.0) as usize;
            let junk: Vec<u8> = (0..len).map(|_| (rng.uniform() * 256.0) as u8).collect();
            let _ = s.send_to(&junk, addr);
            let _ = s.send_to(&hello, addr);
            n += 2;
            std::thread::sleep(Duration::from_micros(200));
        }
        (n, rss)
    });
    let out = ctl.wait(Duration::from_secs(60));
    let (sent, rss) = flood.join().unwrap();
    // The crane's memory under the flood: flat (no buffer, event or name per frame).
    assert!(rss.len() >= 4, "{rss:?}");
    assert!(rss.last().unwrap() - rss[0] < 1024, "serve-plant grew under the flood: {rss:?} KiB");
    assert!(out.status.success(), "{}", text(&out));
    let served = plant.wait(Duration::from_secs(10));
    assert!(served.status.success(), "{}", text(&served));
    assert_moves_within(&read_json(&dir.join("ctl/metrics.json")), 1.0);
    let s = read_json(&dir.join("plant/serve.json"));
    let dropped =
        s["frames"]["dropped_malformed"].as_u64().unwrap() + s["frames"]["dropped_foreign"].as_u64().unwrap();
    assert!(dropped > sent / 2, "{dropped} of {sent} counted: {s}");
    let events = std::fs::read_to_string(dir.join("plant/events.csv")).unwrap();
    assert!(events.lines().filter(|l| l.contains(",dropped,")).count() == 1, "named once: {events}");
}

#[test]
fn a_controller_with_another_sampling_time_is_refused() {
    let dir = scratch("link", "refused");
    let file = short(&dir);
    let other = dir.join("other.toml");
    std::fs::write(&other, std::fs::read_to_string(&file).unwrap() + "\n[simulation]\nts = 0.02\n").unwrap();
    let (plant, addr) = serve_plant(&dir, &file, &[]);
    let out = control(&dir, &other, addr, &["--connect-timeout", "2"]).wait(Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(text(&out).contains("refused the session"), "{}", text(&out));
    assert!(text(&out).contains("0.02"), "{}", text(&out));
    drop(plant);
    assert!(!dir.join("ctl").exists(), "nothing written for a session that never opened");
}

/// The paper's fast experiment (three round trips, 54 s) under the recommended method over the
/// link: every move within 1 mm, and the swing as offline (identical when no sample was lost).
/// Only with `CRANE_LINK_FULL=1` (`.ci/run` sets it): a minute of real time.
#[test]
fn the_fast_experiment_over_the_link_under_the_recommended_method() {
    if std::env::var_os("CRANE_LINK_FULL").is_none() {
        eprintln!("skipped: set CRANE_LINK_FULL=1 to run the 54 s experiment in real time");
        return;
    }
    let dir = scratch("link", "fast");
    let file = common::experiments().join("fast.toml");
    let (plant, addr) = serve_plant(&dir, &file, &[]);
    let ctl = control(&dir, &file, addr, &["--method", "zvd-damped"]).wait(Duration::from_secs(120));
    assert!(ctl.status.success(), "{}", text(&ctl));
    let served = plant.wait(Duration::from_secs(10));
    assert!(served.status.success(), "{}", text(&served));
    let m = read_json(&dir.join("ctl/metrics.json"));
    assert_moves_within(&m, 1.0);
    for mv in m["move_time_s"].as_array().unwrap() {
        assert!(mv["actual"].as_f64().is_some(), "{mv}");
    }
    let offline = crane(&["run", file.to_str().unwrap(), "--method", "zvd-damped", "--out", "offline"], &dir);
    assert!(offline.status.success());
    let off = read_json(&dir.join("offline/metrics.json"));
    let link = read_json(&dir.join("ctl/link.json"));
    let lost = link["frames"]["samples_lost"].as_u64().unwrap();
    // A command that came after its sample's wait is held from the next sample on (README, Known
    // gaps of the real-time side): the run is then the offline one only approximately.
    let late = read_json(&dir.join("plant/serve.json"))["frames"]["commands_late"].as_u64().unwrap();
    for axis in ["x", "y"] {
        let (a, b) = (num(&m["max_swing_deg"][axis]), num(&off["max_swing_deg"][axis]));
        eprintln!("max swing {axis}: {a} deg over the link, {b} deg offline ({lost} samples lost, {late} commands late)");
        assert!((a - b).abs() < 0.05, "{axis}: {a} vs {b}");
    }
    if lost == 0 && late == 0 {
        assert_eq!(m["max_swing_deg"], off["max_swing_deg"]);
        assert_eq!(m["final_error_mm"], off["final_error_mm"]);
    }
}

/// A load cell weighs the simulated crane's load: over a link there is none to weigh, so `crane
/// control` refuses the key with the way out (the crane's weighed load as `[crane] load_mass`)
/// before it connects, and writes nothing.
#[test]
fn a_load_cell_is_refused_over_a_link() {
    let dir = scratch("link", "load_cell");
    let file = short(&dir);
    let weighed = dir.join("weighed.toml");
    std::fs::write(&weighed, std::fs::read_to_string(&file).unwrap() + "\n[sensors]\nload_cell = 0.01\n")
        .unwrap();
    let addr: SocketAddr = "127.0.0.1:9".parse().unwrap();
    let out = control(&dir, &weighed, addr, &["--connect-timeout", "2"]).wait(Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("load_cell") && text(&out).contains("[crane] load_mass"), "{}", text(&out));
    assert!(!dir.join("ctl").exists(), "nothing written");
}

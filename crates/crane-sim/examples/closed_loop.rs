//! Runs the fast experiment under a method N times, with its log or for its metrics alone, for
//! instruction counts and wall-clock times of the whole loop: `valgrind --tool=callgrind
//! target/release/examples/closed_loop III 1 log`, or `time target/release/examples/closed_loop
//! zvd-damped 30`. The criterion benchmark `realtime` times the logged run of III.

fn main() {
    let method = std::env::args().nth(1).unwrap_or_else(|| "III".into());
    let n: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let log = std::env::args().nth(3).is_some_and(|s| s == "log");
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast")
        .expect("the built-in experiment")
        .with_method(&method)
        .unwrap_or_else(|e| panic!("{e}"));
    for _ in 0..n {
        if log {
            std::hint::black_box(crane_sim::run(&exp).expect("runs"));
        } else {
            std::hint::black_box(crane_sim::run_metrics(&exp).expect("runs"));
        }
    }
}

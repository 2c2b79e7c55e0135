//! Files a run leaves behind: `log.csv` (one row per sample, SI units), `metrics.json`,
//! `events.csv`. Every file is written to a temporary name in its directory and renamed, so a
//! failed run leaves no partial file.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use crate::run::RunResult;

/// Columns of `log.csv`, in order. SI units: m, rad, m/s, rad/s, m/s², N, V.
pub const COLUMNS: &[&str] = &[
    "t",
    "x",
    "y",
    "l",
    "theta_x",
    "theta_y",
    "vx",
    "vy",
    "vl",
    "omega_x",
    "omega_y",
    "x_meas",
    "y_meas",
    "l_meas",
    "theta_x_meas",
    "theta_y_meas",
    "x_ref",
    "y_ref",
    "l_ref",
    "vx_ref",
    "vy_ref",
    "vl_ref",
    "ax_ref",
    "ay_ref",
    "al_ref",
    "ax_corr",
    "ay_corr",
    "ax_cmd",
    "ay_cmd",
    "al_cmd",
    "x_nom",
    "y_nom",
    "l_nom",
    "vx_nom",
    "vy_nom",
    "vl_nom",
    "ax_nom",
    "ay_nom",
    "al_nom",
    "theta_x_hat",
    "theta_y_hat",
    "omega_x_hat",
    "omega_y_hat",
    "x_hat",
    "y_hat",
    "l_hat",
    "vx_hat",
    "vy_hat",
    "vl_hat",
    "fd_x",
    "fd_y",
    "fd_l",
    "u_fb_x",
    "u_fb_y",
    "u_fb_l",
    "u_ff_x",
    "u_ff_y",
    "u_ff_l",
    "u_x",
    "u_y",
    "u_l",
    "zone",
    "move",
];

/// The log as CSV text.
pub fn log_csv(r: &RunResult) -> String {
    let mut s = String::with_capacity(r.samples.len() * 900);
    s.push_str(&COLUMNS.join(","));
    s.push('\n');
    for x in &r.samples {
        let mut v: Vec<f64> = Vec::with_capacity(64);
        v.push(x.t);
        v.extend(x.state.q);
        v.extend(x.state.v);
        v.extend(x.measured);
        v.extend(x.reference.iter().map(|r| r[0]));
        v.extend(x.reference.iter().map(|r| r[1]));
        v.extend(x.accel_ref);
        v.extend(x.accel_corr);
        v.extend(x.command);
        v.extend(x.nominal.iter().map(|r| r[0]));
        v.extend(x.nominal.iter().map(|r| r[1]));
        v.extend(x.nominal.iter().map(|r| r[2]));
        v.extend([
            x.swing_estimate[0][0],
            x.swing_estimate[1][0],
            x.swing_estimate[0][1],
            x.swing_estimate[1][1],
        ]);
        v.extend(x.estimate.iter().map(|r| r[0]));
        v.extend(x.estimate.iter().map(|r| r[1]));
        v.extend(x.disturbance);
        v.extend(x.feedback);
        v.extend(x.feedforward);
        v.extend(x.volts);
        for (i, f) in v.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let _ = write!(s, "{f}");
        }
        let fault = x.fault.map(|f| f.kind.name()).unwrap_or("none");
        let _ = writeln!(s, ",{},{},{},{}", x.rejected, x.zone.name(), x.move_index + 1, fault);
    }
    s
}

/// Events as CSV text.
pub fn events_csv(r: &RunResult) -> String {
    let mut s = String::from("t,kind,detail\n");
    for e in &r.events {
        let _ = writeln!(s, "{},{},\"{}\"", e.t, e.kind, e.detail.replace('"', "'"));
    }
    s
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

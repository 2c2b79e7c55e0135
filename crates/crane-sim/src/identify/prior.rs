//! What `identify` is told rather than finds: `K_e`, `r_g`, `R_p` of each axis, `g`, the voltage
//! limit, and the values a fit falls back to (the load mass when the swing is not measured).
//!
//! From the `[crane]` section of a TOML file, read by the experiment parser itself (so its keys,
//! ranges and messages are those of an experiment file), or Table 1 without a file.

use std::path::Path;

use crane_model::CraneParams;

use crate::experiment::{self, ExperimentError};

/// The known part of the crane.
#[derive(Clone, Debug, PartialEq)]
pub struct Prior {
    /// The crane as the file gives it (Table 1 where it gives nothing).
    pub params: CraneParams,
    /// `[controller] voltage_limit` \[V\] (24 V by default).
    pub voltage_limit: [f64; 3],
    /// Where it came from, for the report.
    pub source: String,
}

impl Prior {
    /// Table 1 with `m = 0.8 kg`, 24 V.
    pub fn table1() -> Self {
        Prior {
            params: CraneParams::default(),
            voltage_limit: [24.0; 3],
            source: "Table 1 (no --crane file)".into(),
        }
    }

    /// Reads the `[crane]` (and `[controller] voltage_limit`) of a TOML file: an experiment file,
    /// or a fragment such as `identify` writes.
    pub fn load(path: &Path) -> Result<Self, ExperimentError> {
        let (src, file, _) = experiment::read(path)?;
        Self::parse(&src, &file)
    }

    /// As [`Prior::load`], from text; `file` names it in errors.
    pub fn parse(src: &str, file: &str) -> Result<Self, ExperimentError> {
        let table: toml::Table = toml::from_str(src).map_err(|e| experiment::toml_error(src, file, &e))?;
        let crane = table.get("crane").and_then(|c| c.as_table());
        for axis in ["x", "y", "l"] {
            let drive = crane.and_then(|c| c.get(axis)).and_then(|a| a.get("drive")).and_then(|d| d.as_str());
            if let Some(d) = drive.filter(|d| *d != "voltage") {
                let key = format!("crane.{axis}.drive");
                return Err(ExperimentError {
                    file: file.to_string(),
                    line: experiment::locate_key(src, &key),
                    key: Some(key),
                    message: format!("\"{d}\": identify fits the paper's voltage-driven axis (7)–(9) only"),
                });
            }
        }
        // A fragment has no drive; the parser wants one. Appended at the end, it moves no line.
        let full = if table.contains_key("trajectory") || table.contains_key("open_loop") {
            src.to_string()
        } else {
            format!("{src}\n[open_loop]\nschedule = [[0.0, 0.0, 0.0, 0.0]]\n")
        };
        let exp = crate::parse(&full, file, "crane")?;
        Ok(Prior {
            params: exp.controller.params,
            voltage_limit: exp.controller.voltage_limit,
            source: file.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fragment_gives_its_crane_and_table_1_elsewhere() {
        let p = Prior::parse("[crane]\nload_mass = 1.5\n[crane.y]\nvoltage_gain = 2e-3\n", "c.toml").unwrap();
        assert_eq!(p.params.load_mass, 1.5);
        assert_eq!(p.params.y.voltage_gain, 2e-3);
        assert_eq!(p.params.x, CraneParams::default().x);
        assert_eq!(p.voltage_limit, [24.0; 3]);
        assert_eq!(p.source, "c.toml");
    }

    #[test]
    fn an_experiment_file_gives_its_crane_and_voltage_limit() {
        let src = format!(
            "{}\n[crane]\nload_mass = 0.9\n",
            crate::SLOW_TOML.replace("[controller]", "[controller]\nvoltage_limit = [20.0, 20.0, 22.0]")
        );
        let p = Prior::parse(&src, "slow.toml").unwrap();
        assert_eq!(p.params.load_mass, 0.9);
        assert_eq!(p.voltage_limit, [20.0, 20.0, 22.0]);
    }

    #[test]
    fn bad_values_and_other_drives_are_named() {
        let e = Prior::parse("[crane.x]\ninertia = -1.0\n", "c.toml").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("crane.x.inertia"), "{e}");
        assert_eq!(e.line, Some(2), "{e}");
        let e = Prior::parse("[crane.l]\ndrive = \"force\"\nmass = 3.0\n", "c.toml").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("crane.l.drive"), "{e}");
        assert!(e.message.contains("voltage"), "{e}");
        let e = Prior::parse("[crane\n", "c.toml").unwrap_err();
        assert_eq!(e.line, Some(1), "{e}");
    }
}

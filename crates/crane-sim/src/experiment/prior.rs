//! What `crane identify` is told rather than finds ([`crane_identify::Prior`]): the `[crane]`
//! section of a TOML file (an experiment file, or a fragment such as `identify` writes) and its
//! `[controller]` command limits, read by the same section parsers as an experiment (so its
//! keys, ranges and messages are an experiment file's); the file's other sections are left alone.

use std::path::Path;

use crane_control::Description;
use crane_identify::Prior;
use crane_runtime::FileError;
use serde::Deserialize;

use super::keys::{locate_key, toml_error, Ctx};
use super::{controller, crane, MAX_FILE_BYTES};

/// The sections of a file that a prior reads; others are ignored.
#[derive(Deserialize)]
struct PriorFile {
    crane: Option<crane::CraneSection>,
    controller: Option<controller::ControllerSection>,
}

/// Reads the prior of a TOML file.
pub fn load_prior(path: &Path) -> Result<Prior, FileError> {
    let file = path.display().to_string();
    let bytes = crane_runtime::files::read_bytes(path, MAX_FILE_BYTES, "a crane description")?;
    let src = String::from_utf8(bytes).map_err(|e| FileError::new(&file, format!("not UTF-8 text: {e}")))?;
    parse_prior(&src, &file)
}

/// The prior of TOML text; `file` names it in errors and in the report.
pub fn parse_prior(src: &str, file: &str) -> Result<Prior, FileError> {
    let ctx = Ctx { file, src };
    let f: PriorFile = toml::from_str(src).map_err(|e| toml_error(src, file, &e))?;
    for (axis, section) in f.crane.iter().flat_map(|c| c.axes()) {
        if let Some(d) = section.and_then(|s| s.drive_name()).filter(|d| *d != "voltage") {
            let key = format!("crane.{axis}.drive");
            return Err(FileError {
                line: locate_key(src, &key),
                key: Some(key),
                ..FileError::new(
                    file,
                    format!("\"{d}\": identify fits the paper's voltage-driven axis (7)–(9) only"),
                )
            });
        }
    }
    let mut desc = Description { crane: crane::believed(&ctx, f.crane.as_ref())?, ..Description::default() };
    if let Some(c) = &f.controller {
        controller::gains(&ctx, c, &mut desc)?;
    }
    Ok(Prior { params: desc.crane, voltage_limit: desc.command_limit, source: file.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_model::CraneParams;

    #[test]
    fn a_fragment_gives_its_crane_and_table_1_elsewhere() {
        let p = parse_prior("[crane]\nload_mass = 1.5\n[crane.y]\nvoltage_gain = 2e-3\n", "c.toml").unwrap();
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
        let p = parse_prior(&src, "slow.toml").unwrap();
        assert_eq!(p.params.load_mass, 0.9);
        assert_eq!(p.voltage_limit, [20.0, 20.0, 22.0]);
    }

    #[test]
    fn bad_values_and_other_drives_are_named() {
        let e = parse_prior("[crane.x]\ninertia = -1.0\n", "c.toml").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("crane.x.inertia"), "{e}");
        assert_eq!(e.line, Some(2), "{e}");
        let e = parse_prior("[crane.l]\ndrive = \"force\"\nmass = 3.0\n", "c.toml").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("crane.l.drive"), "{e}");
        assert!(e.message.contains("voltage"), "{e}");
        let e = parse_prior("[crane\n", "c.toml").unwrap_err();
        assert_eq!(e.line, Some(1), "{e}");
    }
}

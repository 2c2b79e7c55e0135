//! Experiment files: what they accept and how they refuse.

use crane_sim::experiment::{locate_key, Drive};
use crane_sim::parse;

fn err(src: &str) -> crane_runtime::FileError {
    parse(src, "bad.toml", "bad").unwrap_err()
}

#[test]
fn presets_and_explicit_moves_parse() {
    let e = parse("[trajectory]\npreset = \"slow\"\nrepetitions = 2\ndwell = 1.5\n", "a.toml", "a").unwrap();
    match &e.drive {
        Drive::ClosedLoop(p) => {
            assert_eq!(p.moves().len(), 4);
            assert_eq!(p.moves()[0].t_f, 9.0);
            assert_eq!(p.moves()[0].dwell, 1.5);
        }
        _ => panic!(),
    }
    let src =
        "[trajectory]\nstart = [0.1, 0.1, 0.3]\n[[trajectory.moves]]\nto = [0.6, 0.2]\nrope_lift = 0.2\n\
               [[trajectory.moves]]\nto = [0.1, 0.1]\nt_b = 2.0\nt_f = 6.0\nhoist_blend = 1.0\n";
    let e = parse(src, "m.toml", "m").unwrap();
    match &e.drive {
        Drive::ClosedLoop(p) => {
            let m = p.moves();
            assert_eq!(m.len(), 2);
            // The first move was designed: the 0.1 m lift at 0.1 m/s and 0.1 m/s² needs 2 s of
            // accelerating zone, and t_f ≥ 2·t_b leaves 0.5 m for 2 s at 0.25 m/s.
            assert!((m[0].t_b - 2.0).abs() < 1e-9, "{}", m[0].t_b);
            assert!((m[0].t_f - 4.0).abs() < 1e-9, "{}", m[0].t_f);
            assert_eq!(m[1].t_f, 6.0);
            assert_eq!(m[1].rope_start, 0.3);
        }
        _ => panic!(),
    }
    assert_eq!(e.initial.q, [0.1, 0.1, 0.3, 0.0, 0.0]);
    let e = parse("[open_loop]\nschedule = [[0, 1, 0, -1], [1, 0, 0, -1]]\n", "o.toml", "o").unwrap();
    assert!(matches!(e.drive, Drive::OpenLoop(ref s) if s.len() == 2));
}

#[test]
fn errors_name_the_file_the_line_and_the_key() {
    let e = err("[trajectory]\npreset = \"fast\"\n\n[crane]\nload_mas = 0.8\n");
    assert_eq!(e.line, Some(5), "{e}");
    assert!(e.to_string().starts_with("bad.toml:5:") && e.message.contains("load_mas"), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\ndwell = \"long\"\n");
    assert_eq!(e.line, Some(3), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\n[crane.x]\ninertia = -1.0\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("crane.x.inertia")), "{e}");
    assert!(e.message.contains("-1") && e.message.contains("moving mass, is in [0.1, 1e6] kg"), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\n[plant.l]\ncoulomb_pos = nan\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("plant.l.coulomb_pos")), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\ndwell = 1e300\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(3), Some("trajectory.dwell")), "{e}");

    let e = err("[trajectory]\npreset = \"medium\"\n");
    assert_eq!(e.key.as_deref(), Some("trajectory.preset"));

    let e = err("[trajectory]\npreset = \"fast\"\n[workspace]\nl = { min = 0.25, max = 0.6 }\n");
    assert_eq!(e.key.as_deref(), Some("trajectory.rope_start"), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\n[controller]\nscenario = \"IV\"\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("controller.scenario")));

    let e = err("[trajectory]\npreset = \"fast\"\n[controller.x]\nfeedback = [1290.0, -300.0]\n");
    assert_eq!(e.key.as_deref(), Some("controller.x"), "{e}");
    assert!(e.message.contains("A-BK"), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\n[controller]\nswing_gain = [0.1, 0.17]\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("controller.swing_gain")), "{e}");
    assert!(e.message.contains("(43)"), "{e}");

    for bad in ["-1.0", "61.0", "nan"] {
        let e = err(&format!("[trajectory]\npreset = \"fast\"\n[controller]\narrival_wait = {bad}\n"));
        assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("controller.arrival_wait")), "{e}");
        assert!(e.message.contains("[0, 60] s"), "{e}");
    }

    let e = err("[trajectory]\npreset = \"fast\"\n[controller]\nfriction_estimate = 1\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("controller.friction_estimate")), "{e}");
    assert!(e.message.contains("bool"), "{e}");

    let e = err("[trajectory]\n[[trajectory.moves]]\nto = [0.9, 0.2]\n");
    assert!(e.key.as_deref().unwrap().starts_with("trajectory.moves[0]"), "{e}");

    let e = err("[simulation]\nduration = 10\n");
    assert!(e.message.contains("[trajectory] or an [open_loop]"), "{e}");

    let e = err("");
    assert!(e.message.contains("[trajectory] or an [open_loop]"), "{e}");

    let e = err("[trajectory\npreset = \"fast\"\n");
    assert_eq!(e.line, Some(1), "{e}");

    let e = err("[trajectory]\npreset = \"fast\"\n[initial]\nl = 0.9\n");
    assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("initial.l")), "{e}");

    let e = err("[open_loop]\nschedule = [[0, 30, 0, 0]]\n");
    assert_eq!(e.key.as_deref(), Some("open_loop.schedule"), "{e}");
}

#[test]
fn locating_keys_understands_sections_and_dotted_keys() {
    let src = "[crane]\nload_mass = 1\nx.inertia = 2\n\n[crane.y]\n# comment\ndamping = 3\n";
    assert_eq!(locate_key(src, "crane.load_mass"), Some(2));
    assert_eq!(locate_key(src, "crane.x.inertia"), Some(3));
    assert_eq!(locate_key(src, "crane.y.damping"), Some(7));
    assert_eq!(locate_key(src, "crane.l.damping"), None);
}

//! `lightprop stability --quick`: every case runs and every check passes (but for the
//! shortfalls in tests/targets.ron), and the mitigations measure better than the unmitigated
//! renders they are built against.
use crate::harness::{gpu, gpu_lock};
use crate::targets;
use lightprop::stability::{
    self, Check, Op, STABILITY_FORMAT, STABILITY_MARKER, StabilityOptions, StabilityReport,
};
use std::process::Command;

const CASES: [&str; 9] = [
    "flip",
    "light",
    "optical_depth",
    "albedo",
    "banding",
    "polygons",
    "wide_fov",
    "scale",
    "edges",
];

fn value(r: &StabilityReport, case: &str, key: &str) -> f64 {
    *r.case(case)
        .unwrap_or_else(|| panic!("no case {case}"))
        .values
        .get(key)
        .unwrap_or_else(|| panic!("{case}: no value {key}"))
}

#[test]
fn quick_suite_reports_every_case_and_its_mitigations_measure_better() {
    let Some(gpu) = gpu() else {
        return;
    };
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-stability-it-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let report = stability::run(
        gpu,
        &StabilityOptions {
            out: dir.clone(),
            force: false,
            quick: true,
            command: None,
            progress: false,
        },
    )
    .unwrap_or_else(|e| panic!("{e:#}"));

    // The record on disk is the one returned, and names every case.
    let read = StabilityReport::read(&dir).unwrap();
    assert_eq!(read.cases.len(), report.cases.len());
    assert_eq!(read.passed, report.passed);
    assert_eq!(read.format, STABILITY_FORMAT);
    let ids: Vec<&str> = read.cases.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, CASES);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.starts_with(STABILITY_MARKER));
    let mut held = std::collections::BTreeSet::new();
    for c in &read.cases {
        assert!(
            !c.notes.iter().any(|n| n.starts_with("error")),
            "{}: {:?}",
            c.id,
            c.notes
        );
        assert!(!c.checks.is_empty(), "{}: no checks", c.id);
        assert!(md.contains(&format!("## {}", c.title)), "{}", c.id);
        // Every check must pass, but for the shortfalls tests/targets.ron lists.
        for k in &c.checks {
            assert!(!k.reason.is_empty(), "{}: {} has no reason", c.id, k.name);
            let id = format!("stability.{}.{}", c.id, k.name);
            let op = match k.op {
                Op::AtMost => "at most",
                Op::AtLeast => "at least",
            };
            targets::hold(&id, k.pass, k.value, &format!("{op} {}", k.bound));
            held.insert(id);
        }
        assert_eq!(c.pass, c.checks.iter().all(|k| k.pass), "{}", c.id);
        for p in &c.pictures {
            assert!(dir.join(&p.file).is_file(), "{}: {}", c.id, p.file);
        }
        for stem in &c.charts {
            assert!(dir.join(format!("{stem}.svg")).is_file(), "{stem}");
            assert!(dir.join(format!("{stem}.png")).is_file(), "{stem}");
        }
    }
    assert_eq!(
        read.passed,
        read.cases.iter().filter(|c| c.pass).count(),
        "passed count"
    );
    targets::all_held("stability.", &held);

    // The flip blend lowers the largest neighbour FLIP of multiple scattering, whose slicing
    // pops at the flip without it.
    let off = value(&read, "flip", "multiple/off/max");
    let blend = value(&read, "flip", "multiple/blend/max");
    assert!(blend < 0.8 * off, "flip blend {blend} vs unmitigated {off}");
    assert!(
        value(&read, "flip", "multiple/off/pop_ratio") > 1.5,
        "no pop to mitigate"
    );
    // Jitter lowers banding on the box at 16 slices and on the thin slab.
    let (b0, b1) = (
        value(&read, "banding", "16/banding"),
        value(&read, "banding", "16/banding_jitter"),
    );
    assert!(b1 < 0.7 * b0, "banding jittered {b1} vs {b0}");
    assert!(
        value(&read, "banding", "thin/banding_jitter") < value(&read, "banding", "thin/banding")
    );
    // Supersampling the eye lowers the error at polygon edges.
    assert!(
        value(&read, "edges", "x2/flip") < value(&read, "edges", "x1/flip"),
        "supersampled edges are no closer to the path tracer"
    );
    // The same scene x1e-3 and x1e3 renders the same (FLIP 0.01).
    for k in ["x0.001", "x1000"] {
        let f = value(&read, "scale", &format!("mixed_hard.ron/{k}/flip"));
        assert!(f <= 0.01, "{k}: FLIP {f}");
    }
    // No NaN at any optical depth or albedo 1.
    for c in ["optical_depth", "albedo"] {
        for k in &read.case(c).unwrap().checks {
            if k.name.contains("non-finite") {
                assert!(k.pass, "{c}: {}", k.name);
            }
        }
    }

    // A failing bound is reported as a failure in the report.
    let mut failing = read.clone();
    let case = &mut failing.cases[0];
    let k = &case.checks[0];
    case.checks[0] = Check::new(
        k.name.clone(),
        k.bound * 2.0 + 1.0,
        Op::AtMost,
        k.bound,
        "x",
    );
    case.pass = false;
    assert!(!case.checks[0].pass);
    assert!(stability::markdown(&failing).contains("| **FAIL** |"));

    // The folder now holds our report: a second run may write into it; a user's report.md
    // is refused.
    stability::prepare_output(&dir, false).unwrap();
    std::fs::write(dir.join("report.md"), "# my notes\n").unwrap();
    let e = stability::prepare_output(&dir, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--force"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stability_command_refuses_a_bad_output_before_rendering() {
    let dir = std::env::temp_dir().join(format!("lightprop-stability-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, b"precious").unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .args(["stability", "--quick", "-o"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("not a folder"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), b"precious");
    // A folder with someone else's report.md.
    let user = dir.join("user");
    std::fs::create_dir_all(&user).unwrap();
    std::fs::write(user.join("report.md"), b"# mine").unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .args(["stability", "--quick", "-o"])
        .arg(&user)
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(user.join("report.md")).unwrap(), b"# mine");
    let _ = std::fs::remove_dir_all(&dir);
}

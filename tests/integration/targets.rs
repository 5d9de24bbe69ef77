//! Targets that stay visible (`tests/targets.ron`). A test holds what users need with
//! [`hold`]: a target that is met passes; one that is not fails, unless the registry lists it
//! as a known shortfall with the value measured when it was entered. A listed shortfall that
//! is met now fails too, until its entry is removed, so the registry never hides a target that
//! was reached; and so does one whose value moved more than [`DRIFT`] from the registered
//! measurement, so an entry cannot hide a regression (or a deliberate error) either. Every
//! shortfall a run meets is printed and written to `target/shortfalls/<id>.txt`, which
//! `.ci/run` lists after the tests.

use super::harness::root;
use serde::Deserialize;
use std::collections::BTreeSet;
use std::sync::OnceLock;

/// One known shortfall.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shortfall {
    /// `family.what`, as the test that holds it names it.
    pub id: String,
    /// What users need, in words (the bound the test holds).
    pub target: String,
    /// The value measured when the entry was made.
    pub measured: f64,
    /// Where it was measured.
    pub on: String,
    /// Why it is short, and what is planned.
    pub why: String,
}

/// How far (relative) a shortfall's value may move from its registered measurement before the
/// test fails: past it the entry must be measured again and updated, with the reason.
pub const DRIFT: f64 = 0.1;

/// The registry, read once.
pub fn registry() -> &'static [Shortfall] {
    static REGISTRY: OnceLock<Vec<Shortfall>> = OnceLock::new();
    REGISTRY.get_or_init(|| {
        let path = root().join("tests/targets.ron");
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let list: Vec<Shortfall> =
            ron::from_str(&text).unwrap_or_else(|e| panic!("{}:{e}", path.display()));
        let mut ids = BTreeSet::new();
        for s in &list {
            assert!(ids.insert(&s.id), "tests/targets.ron lists {} twice", s.id);
        }
        list
    })
}

/// Holds target `id`: `met` says whether `value` meets `target` (what users need, in words).
pub fn hold(id: &str, met: bool, value: f64, target: &str) {
    let entry = registry().iter().find(|s| s.id == id);
    match (met, entry) {
        (true, None) => {}
        (false, None) => panic!(
            "target {id} missed: {value:.4} against {target}; fix it, or (only with a reason) \
             register it as a shortfall in tests/targets.ron"
        ),
        (true, Some(_)) => panic!(
            "target {id} is met now ({value:.4} against {target}): remove its entry from \
             tests/targets.ron"
        ),
        (false, Some(s)) => {
            let moved = (value - s.measured).abs();
            assert!(
                moved <= DRIFT * s.measured.abs().max(1e-9),
                "target {id} missed, and its value moved from the registered {:.4} to \
                 {value:.4} (more than {:.0}%): a regression, or a change to measure again and \
                 record in tests/targets.ron with its reason",
                s.measured,
                DRIFT * 100.0
            );
            let line = format!(
                "SHORTFALL {id}: {value:.4} against {target} (registered {:.4} on {}; {})",
                s.measured, s.on, s.why
            );
            eprintln!("{line}");
            let dir = root().join("target/shortfalls");
            let file: String = id
                .chars()
                .map(|c| {
                    if c.is_alphanumeric() || c == '.' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            if std::fs::create_dir_all(&dir).is_ok() {
                let _ = std::fs::write(dir.join(format!("{file}.txt")), line + "\n");
            }
        }
    }
}

/// Fails when the registry lists a shortfall of `family` (`"stability."`, say) that the test
/// holding the family did not meet: an entry nobody holds any more.
pub fn all_held(family: &str, held: &BTreeSet<String>) {
    let stale: Vec<&str> = registry()
        .iter()
        .filter(|s| s.id.starts_with(family) && !held.contains(&s.id))
        .map(|s| s.id.as_str())
        .collect();
    assert!(
        stale.is_empty(),
        "tests/targets.ron lists shortfalls no test holds: {stale:?}"
    );
}

#[test]
fn the_registry_reads_and_every_entry_has_a_reason() {
    for s in registry() {
        assert!(s.id.contains('.'), "{}: an id is family.what", s.id);
        assert!(
            !s.target.is_empty() && !s.why.is_empty() && !s.on.is_empty(),
            "{}",
            s.id
        );
        assert!(s.measured.is_finite(), "{}", s.id);
    }
}

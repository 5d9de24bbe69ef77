//! The hostile-input corpus (`tests/corpus/`, described in its README.md): every case of
//! `tests/corpus/manifest.ron` runs the built CLI on its input files, under a time bound
//! (`timeout`) and an address-space bound (`prlimit --as`), with its peak resident memory
//! measured (`/usr/bin/time -f %M`, where installed), and is held to its expected exit status,
//! message fragments, no panic, no output left behind, and its inputs unchanged.
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(rename = "Corpus")]
struct Manifest {
    /// Texts with `$1`, `$2`, ... holes, for [`Content::Fill`].
    templates: BTreeMap<String, String>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// What is hostile: scene, pipeline, sweep, nrrd, metaimage, raw, obj, texture, cli, output.
    kind: String,
    /// Arguments after `lightprop`; `{dir}` is the case's folder, `{root}` the repository.
    args: Vec<String>,
    #[serde(default)]
    files: Vec<(String, Content)>,
    exit: i32,
    /// Fragments stdout + stderr must each hold.
    #[serde(default)]
    expect: Vec<String>,
    /// Files (relative to the case's folder) the run must create; any other new file fails.
    #[serde(default)]
    creates: Vec<String>,
    /// Needs an adapter (skipped with LIGHTPROP_SKIP_GPU_TESTS=1).
    #[serde(default)]
    gpu: bool,
    /// Runs with `{dir}/full`, a 1 MiB tmpfs filled to the last byte (skipped where mounting
    /// is not allowed).
    #[serde(default)]
    full_disk: bool,
    /// With `full_disk`: bytes left free after filling (so a run can write part of its output
    /// before the disk is full).
    #[serde(default)]
    free_bytes: u64,
    /// Environment variables set for the run.
    #[serde(default)]
    env: Vec<(String, String)>,
    #[serde(default = "default_rss")]
    max_rss_mib: u64,
    /// The address-space cap in MiB (`prlimit --as`; default 16 GiB): a lower one makes the
    /// device's allocations fail (an out-of-memory injected). Skipped without prlimit.
    #[serde(default)]
    address_mib: Option<u64>,
    #[serde(default = "default_seconds")]
    max_seconds: u64,
}

fn default_rss() -> u64 {
    1024
}

fn default_seconds() -> u64 {
    30
}

/// A file a case writes before it runs.
#[derive(Deserialize)]
enum Content {
    /// UTF-8 text; `{dir}` and `{root}` are replaced.
    Text(String),
    /// A template of the manifest with its holes filled.
    Fill(String, Vec<String>),
    /// Bytes: the text's characters as UTF-8, except that `\xNN` is the byte NN.
    Bytes(String),
    /// `head`, then a gzip stream of `zeros` zero bytes, as `members` concatenated gzip
    /// members of `zeros / members` bytes each (a small file that inflates to a lot).
    Gzip {
        head: String,
        zeros: u64,
        members: u32,
    },
    /// `head`, then a zlib stream of `zeros` zero bytes.
    Zlib { head: String, zeros: u64 },
    /// `head`, then `count` copies of `unit`.
    Repeat {
        head: String,
        unit: String,
        count: u64,
    },
    /// A symbolic link to this path (`/dev/zero`, say).
    Link(String),
    /// A copy of a repository file.
    Copy(String),
    /// A copy of a repository file with `bytes` (as in `Bytes`) written over it from byte
    /// `at` on: one damaged field in a real file.
    Damaged {
        from: String,
        at: usize,
        bytes: String,
    },
}

fn fill(text: &str, dir: &Path) -> String {
    text.replace("{dir}", &dir.display().to_string())
        .replace("{root}", &super::harness::root().display().to_string())
}

fn bytes_of(text: &str) -> Vec<u8> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("\\x") {
        out.extend_from_slice(&rest.as_bytes()[..i]);
        let hex = &rest[i + 2..i + 4];
        out.push(u8::from_str_radix(hex, 16).unwrap_or_else(|_| panic!("bad \\x{hex}")));
        rest = &rest[i + 4..];
    }
    out.extend_from_slice(rest.as_bytes());
    out
}

fn write_content(path: &Path, content: &Content, templates: &BTreeMap<String, String>) {
    use flate2::{Compression, write::GzEncoder, write::ZlibEncoder};
    let dir = path.parent().unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let zeros = |w: &mut dyn Write, n: u64| {
        let chunk = vec![0u8; 1 << 20];
        let mut left = n;
        while left > 0 {
            let k = left.min(chunk.len() as u64) as usize;
            w.write_all(&chunk[..k]).unwrap();
            left -= k as u64;
        }
    };
    let bytes = match content {
        Content::Text(t) => fill(t, dir).into_bytes(),
        Content::Fill(name, args) => {
            let mut t = templates
                .get(name)
                .unwrap_or_else(|| panic!("no template `{name}`"))
                .clone();
            for (i, a) in args.iter().enumerate().rev() {
                t = t.replace(&format!("${}", i + 1), a);
            }
            fill(&t, dir).into_bytes()
        }
        Content::Bytes(t) => bytes_of(&fill(t, dir)),
        Content::Gzip {
            head,
            zeros: n,
            members,
        } => {
            let mut out = bytes_of(head);
            let mut e = GzEncoder::new(Vec::new(), Compression::fast());
            zeros(&mut e, n / *members as u64);
            let member = e.finish().unwrap();
            for _ in 0..*members {
                out.extend_from_slice(&member);
            }
            out
        }
        Content::Zlib { head, zeros: n } => {
            let mut out = bytes_of(head);
            let mut e = ZlibEncoder::new(Vec::new(), Compression::fast());
            zeros(&mut e, *n);
            out.extend_from_slice(&e.finish().unwrap());
            out
        }
        Content::Repeat { head, unit, count } => {
            let mut out = bytes_of(head);
            let unit = bytes_of(unit);
            for _ in 0..*count {
                out.extend_from_slice(&unit);
            }
            out
        }
        Content::Link(target) => {
            let _ = std::fs::remove_file(path);
            std::os::unix::fs::symlink(target, path).unwrap();
            return;
        }
        Content::Copy(p) => std::fs::read(super::harness::root().join(p)).unwrap(),
        Content::Damaged { from, at, bytes } => {
            let mut out = std::fs::read(super::harness::root().join(from)).unwrap();
            let patch = bytes_of(bytes);
            assert!(
                *at + patch.len() <= out.len(),
                "{from}: damage past its end"
            );
            out[*at..*at + patch.len()].copy_from_slice(&patch);
            out
        }
    };
    std::fs::write(path, bytes).unwrap();
}

/// Every file under `dir` (recursively, not following links) with its length and a hash.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, u64)> {
    use std::hash::{Hash, Hasher};
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let Ok(meta) = std::fs::symlink_metadata(&p) else {
                continue;
            };
            if meta.is_dir() {
                stack.push(p);
                continue;
            }
            let hash = if meta.is_file() && meta.len() <= 8 << 20 {
                let mut h = std::collections::hash_map::DefaultHasher::new();
                std::fs::read(&p).unwrap_or_default().hash(&mut h);
                h.finish()
            } else {
                0
            };
            out.insert(
                p.strip_prefix(dir).unwrap().to_path_buf(),
                (meta.len(), hash),
            );
        }
    }
    out
}

fn tool(name: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {name}"))
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A 1 MiB tmpfs at `dir`; `Err` says why not (no permission).
fn mount_tmpfs(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).unwrap();
    let out = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(dir)
        .output()
        .map_err(|e| format!("cannot run mount: {e}"))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
    }
    Ok(())
}

/// Fills the file system of `dir` to its last byte, then frees `free` bytes (whole pages on a
/// tmpfs).
fn fill_disk(dir: &Path, free: u64) {
    let mut f = std::fs::File::create(dir.join("filler")).unwrap();
    let block = vec![0u8; 4096];
    while f.write_all(&block).is_ok() {}
    let _ = f.sync_all();
    // Smaller writes take what the blocks left.
    while f.write_all(&block[..1]).is_ok() {}
    let _ = f.sync_all();
    if free > 0 {
        let len = f.metadata().unwrap().len();
        f.set_len(len.saturating_sub(free)).unwrap();
        let _ = f.sync_all();
    }
}

fn unmount(dir: &Path) {
    let _ = Command::new("umount").arg(dir).status();
}

#[test]
fn hostile_inputs_give_clean_errors() {
    let root = super::harness::root();
    let text = std::fs::read_to_string(root.join("tests/corpus/manifest.ron")).unwrap();
    let manifest: Manifest = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(&text)
        .unwrap_or_else(|e| panic!("tests/corpus/manifest.ron: {e}"));
    let skip_gpu = std::env::var("LIGHTPROP_SKIP_GPU_TESTS").is_ok_and(|v| v == "1");
    let time_rss = Path::new("/usr/bin/time").exists();
    let prlimit = tool("prlimit");
    let timeout = tool("timeout");
    if !time_rss {
        eprintln!("corpus: /usr/bin/time is not installed; peak memory is not measured");
    }
    if !prlimit {
        eprintln!("corpus: prlimit is not installed; no address-space bound");
    }
    let base = std::env::temp_dir().join(format!("lightprop-corpus-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let mut names = std::collections::BTreeSet::new();
    let mut failures = Vec::new();
    let mut by_kind: BTreeMap<&str, usize> = BTreeMap::new();
    let mut skipped = 0;
    let mut mount_refused: Option<String> = None;
    let started = Instant::now();
    let _gpu = super::harness::gpu_lock();
    for case in &manifest.cases {
        assert!(names.insert(&case.name), "case `{}` twice", case.name);
        if case.gpu && skip_gpu {
            skipped += 1;
            continue;
        }
        if case.address_mib.is_some() && !prlimit {
            eprintln!("corpus: {}: skipped, prlimit is not installed", case.name);
            skipped += 1;
            continue;
        }
        let dir = base.join(&case.name);
        std::fs::create_dir_all(&dir).unwrap();
        let full = dir.join("full");
        if case.full_disk {
            if let Some(why) = &mount_refused {
                eprintln!(
                    "corpus: {}: skipped, cannot mount a tmpfs: {why}",
                    case.name
                );
                skipped += 1;
                continue;
            }
            if let Err(why) = mount_tmpfs(&full) {
                eprintln!(
                    "corpus: {}: skipped, cannot mount a tmpfs: {why}",
                    case.name
                );
                mount_refused = Some(why);
                skipped += 1;
                continue;
            }
        }
        for (name, content) in &case.files {
            write_content(&dir.join(name), content, &manifest.templates);
        }
        if case.full_disk {
            fill_disk(&full, case.free_bytes);
        }
        let before = snapshot(&dir);
        let meta = base.join(format!("{}.rss", case.name));
        let mut cmd = Command::new(if time_rss { "/usr/bin/time" } else { "env" });
        if time_rss {
            cmd.args(["-f", "%M", "-o"]).arg(&meta);
        }
        if timeout {
            cmd.args(["timeout", "-k", "5", &case.max_seconds.to_string()]);
        }
        if prlimit {
            // The address space, not resident memory: lavapipe maps a lot it never touches.
            let bytes = case.address_mib.unwrap_or(16384) << 20;
            cmd.arg("prlimit").arg(format!("--as={bytes}")).arg("--");
        }
        cmd.arg(env!("CARGO_BIN_EXE_lightprop"));
        cmd.args(case.args.iter().map(|a| fill(a, &dir)));
        cmd.current_dir(&dir).env("NODEVICE_SELECT", "1");
        for (k, v) in &case.env {
            cmd.env(k, v);
        }
        let t0 = Instant::now();
        let out = cmd.output().unwrap();
        let seconds = t0.elapsed().as_secs_f64();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let all = format!("{stdout}{stderr}");
        let mut problems = Vec::new();
        let code = out.status.code().unwrap_or(-1);
        if code == 124 || code == 137 {
            problems.push(format!("timed out after {} s", case.max_seconds));
        } else if code != case.exit {
            problems.push(format!("exit status {code}, expected {}", case.exit));
        }
        if all.contains("panicked") || all.contains("RUST_BACKTRACE") {
            problems.push("panicked".into());
        }
        for e in &case.expect {
            if !all.contains(&fill(e, &dir)) {
                problems.push(format!("no `{e}` in the output"));
            }
        }
        let rss_mib = std::fs::read_to_string(&meta)
            .ok()
            .and_then(|t| t.lines().last()?.trim().parse::<u64>().ok())
            .map(|kib| kib / 1024);
        if let Some(rss) = rss_mib
            && rss > case.max_rss_mib
        {
            problems.push(format!(
                "peak resident memory {rss} MiB, over {} MiB",
                case.max_rss_mib
            ));
        }
        let after = snapshot(&dir);
        for (p, v) in &before {
            match after.get(p) {
                Some(w) if w == v => {}
                Some(_) => problems.push(format!("input {} changed", p.display())),
                None => problems.push(format!("input {} removed", p.display())),
            }
        }
        for p in after.keys().filter(|p| !before.contains_key(*p)) {
            if !case.creates.iter().any(|c| Path::new(c) == p) {
                problems.push(format!("left {} behind", p.display()));
            }
        }
        for c in &case.creates {
            if !after.contains_key(Path::new(c)) {
                problems.push(format!("did not create {c}"));
            }
        }
        if case.full_disk {
            unmount(&full);
        }
        *by_kind.entry(case.kind.as_str()).or_default() += 1;
        eprintln!(
            "corpus: {:<40} {:<9} exit {code} {seconds:5.2} s {} MiB{}",
            case.name,
            case.kind,
            rss_mib.map_or("?".into(), |r| r.to_string()),
            if problems.is_empty() { "" } else { "  FAIL" }
        );
        if !problems.is_empty() {
            failures.push(format!(
                "{} (lightprop {}): {}\n--- output:\n{}",
                case.name,
                case.args.join(" "),
                problems.join("; "),
                all.trim()
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&base);
    eprintln!(
        "corpus: {} cases run ({}), {skipped} skipped, in {:.1} s",
        by_kind.values().sum::<usize>(),
        by_kind
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", "),
        started.elapsed().as_secs_f64()
    );
    assert!(
        manifest.cases.len() >= 150,
        "the corpus holds {} cases; it is meant to hold 150 or more",
        manifest.cases.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {} corpus cases failed:\n\n{}",
        failures.len(),
        manifest.cases.len(),
        failures.join("\n\n")
    );
}

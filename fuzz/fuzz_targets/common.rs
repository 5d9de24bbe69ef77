// Shared by the volume-file targets: a per-process folder on a RAM disk where one is, and a
// memory budget that keeps declared sizes under libFuzzer's RSS limit.
use std::path::PathBuf;

pub fn scratch() -> PathBuf {
    let base = if std::path::Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let dir = base.join(format!("lightprop-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    lightprop_io::set_memory_budget(256 << 20);
    dir
}

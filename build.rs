//! Embeds a hash of the source tree (`TOPO_SOURCE_HASH`), the "code version" of the simulate stage's
//! input hashes: a rebuilt binary with changed physics re-runs the cases it affects.
use std::hash::{Hash, Hasher};

fn visit(dir: &std::path::Path, files: &mut Vec<std::path::PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                visit(&p, files);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    let mut files = Vec::new();
    visit(std::path::Path::new("src"), &mut files);
    files.sort();
    // FNV-like std hasher over names and contents: stable within one toolchain, which is all a cache needs
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for f in &files {
        f.hash(&mut h);
        std::fs::read(f).unwrap_or_default().hash(&mut h);
    }
    println!("cargo:rustc-env=TOPO_SOURCE_HASH={:016x}", h.finish());
}

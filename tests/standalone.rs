//! The repository stands alone: no file of it names a path outside it, so that a clone with
//! nothing beside it builds, tests, benchmarks and reads as this one does.

use std::path::{Component, Path, PathBuf};

/// The repository's files: those git tracks or would (the working tree less what
/// `.gitignore` leaves out, such as the logs of a user's own study runs), or, outside a git
/// checkout, every file but the build output.
fn repository_files(root: &Path) -> Vec<PathBuf> {
    let listed = std::process::Command::new("git")
        .args(["ls-files", "-z", "--cached", "--others", "--exclude-standard"])
        .current_dir(root)
        .output();
    if let Some(out) = listed.ok().filter(|o| o.status.success()) {
        let names = String::from_utf8_lossy(&out.stdout).into_owned();
        return names.split('\0').filter(|n| !n.is_empty()).map(|n| root.join(n)).filter(|p| p.is_file()).collect();
    }
    let mut all = Vec::new();
    files(root, &mut all);
    all
}

/// Every file under `dir` but the build output and the git store.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        let name = entry.file_name();
        if path.is_dir() {
            if name != "target" && name != ".git" {
                files(&path, out);
            }
        } else {
            out.push(path);
        }
    }
}

/// `target` (a relative path written in `file`) resolved from the file's folder, without
/// touching the file system; `None` where it climbs above `root`.
fn resolve(root: &Path, file: &Path, target: &str) -> Option<PathBuf> {
    let mut parts: Vec<Component> = file.parent()?.strip_prefix(root).ok()?.components().collect();
    for c in Path::new(target).components() {
        match c {
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::CurDir => {}
            other => parts.push(other),
        }
    }
    Some(parts.iter().collect())
}

#[test]
fn no_file_refers_to_a_path_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let all = repository_files(root);
    let mut outside = Vec::new();
    let mut relative = 0;
    // This file names the patterns it looks for.
    for file in all.iter().filter(|f| !f.ends_with("tests/standalone.rs")) {
        let Ok(text) = std::fs::read_to_string(file) else { continue };
        for (n, line) in text.lines().enumerate() {
            // Relative paths that start by climbing: `../x`, `../../x`.
            let mut rest = line;
            while let Some(at) = rest.find("../") {
                let start = &rest[at..];
                let end = start.find(|c: char| c.is_whitespace() || "\"'`()[]<>,;".contains(c)).unwrap_or(start.len());
                let target = &start[..end];
                relative += 1;
                // A path that begins earlier ("a/../b") is not climbing from the file's folder.
                let climbing = at == 0 || !rest[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == '/');
                if climbing && resolve(root, file, target).is_none() {
                    outside.push(format!("{}:{}: {target}", file.strip_prefix(root).unwrap().display(), n + 1));
                }
                rest = &start[3..];
            }
            for absolute in ["/work/", "/root/", "/tmp/cemdem"] {
                if line.contains(absolute) {
                    outside.push(format!("{}:{}: {absolute}", file.strip_prefix(root).unwrap().display(), n + 1));
                }
            }
        }
    }
    assert!(relative > 0, "the scan found the repository's own relative paths");
    assert!(outside.is_empty(), "paths outside the repository:\n{}", outside.join("\n"));
}

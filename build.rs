//! Records the git commit the binary was built from, for the recordings' metadata, marked
//! `-dirty` when the sources built differ from that commit: a recording must not claim a
//! commit whose code did not make it.
fn main() {
    let git = |args: &[&str]| std::process::Command::new("git").args(args).output().ok().filter(|o| o.status.success());
    let commit = git(&["rev-parse", "HEAD"])
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let sources = ["src", "build.rs", "Cargo.toml", "Cargo.lock"];
    let mut diff = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    diff.extend(sources);
    let dirty = git(&diff).is_some_and(|o| !o.stdout.is_empty());
    println!("cargo:rustc-env=CEMDEM_GIT_COMMIT={commit}{}", if dirty { "-dirty" } else { "" });
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    println!("cargo:rerun-if-changed=.git/index");
    for path in sources {
        println!("cargo:rerun-if-changed={path}");
    }
}

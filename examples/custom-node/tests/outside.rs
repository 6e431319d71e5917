//! The crate builds when copied outside phonate's workspace, as a user starts
//! their own: nothing inherited from a workspace, the phonate crates as path
//! dependencies pointed at the checkout (README.md, "Use it outside phonate").

use std::path::Path;
use std::process::Command;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if e.file_type().unwrap().is_dir() {
            if e.file_name() != "target" {
                copy_dir(&src, &dst);
            }
        } else {
            std::fs::copy(&src, &dst).unwrap();
        }
    }
}

#[test]
fn when_copied_outside_the_workspace_expect_cargo_check_offline_to_pass() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let repo = here.parent().and_then(Path::parent).unwrap();
    // Under the system's temp dir: no phonate Cargo.toml above it.
    let dest = std::env::temp_dir().join(format!("phonate-custom-node-outside-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dest);
    copy_dir(here, &dest);
    let manifest = std::fs::read_to_string(here.join("Cargo.toml")).unwrap();
    assert!(!manifest.contains(".workspace") && !manifest.contains("workspace = true"), "the manifest inherits from a workspace:\n{manifest}");
    // The one documented edit: the path dependencies point at the checkout.
    let edited = manifest.replace("path = \"../../crates/", &format!("path = \"{}/crates/", repo.display()));
    std::fs::write(dest.join("Cargo.toml"), edited).unwrap();
    // The checkout's lock file, so the same versions resolve offline.
    std::fs::copy(repo.join("Cargo.lock"), dest.join("Cargo.lock")).unwrap();
    // A target dir of its own (the test's cargo holds the workspace's), kept
    // between runs under the workspace's target/ so only the first is slow.
    let target = repo.join("target").join("custom-node-outside");
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["check", "--offline", "--quiet"])
        .current_dir(&dest)
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .expect("cargo runs");
    let _ = std::fs::remove_dir_all(&dest);
    assert!(out.status.success(), "cargo check of the copied crate failed:\n{}", String::from_utf8_lossy(&out.stderr));
}

//! Records `git describe` of the checkout the binary is built from, for the provenance
//! of every results directory (STICKSLIP_BUILD, empty outside a checkout), and links
//! the binary as a position-dependent executable on Linux (GNU). The Python package's
//! build script shares the first part (`record_build`); it has no binary to link.

pub fn main() {
    record_build();
    link_position_dependent();
}

/// STICKSLIP_BUILD: `git describe` of the checkout, empty outside one.
pub fn record_build() {
    let describe = std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--tags"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=STICKSLIP_BUILD={describe}");
    // A new commit or a checkout of another branch changes the description: rerun when
    // HEAD or the index moves, where git keeps them (in a worktree, `.git` is a file and
    // they live under the main repository's .git/worktrees/).
    for name in ["HEAD", "index"] {
        let path = std::process::Command::new("git")
            .args(["rev-parse", "--path-format=absolute", "--git-path", name])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
        if let Some(path) = path.filter(|p| std::path::Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}

/// `-no-pie` for the package's binaries, on Linux with glibc.
pub fn link_position_dependent() {
    // A position-independent binary has about 75 000 relocations that the loader applies
    // at every start, writing 1.6 MB of its pages: 1.3 ms of a 2.5 ms `stickslip
    // --version`, and of every study, on the machines measured (BENCHMARKS.md). The code
    // is compiled as before; only the binary's link changes (not the tests' or the
    // libraries'), and the binary loses address-space randomisation of its own image.
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    let env = std::env::var("CARGO_CFG_TARGET_ENV").unwrap_or_default();
    if os == "linux" && env == "gnu" {
        println!("cargo:rustc-link-arg-bins=-no-pie");
    }
}

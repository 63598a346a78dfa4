//! Checks that the system OpenBLAS (BLAS + LAPACK) that clarabel's semidefinite cones need is
//! installed, when the `sdp` feature is on, and says how to install it if not (openblas-src links
//! it). Debian/Ubuntu: `apt-get install libopenblas-dev`.

use std::path::Path;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=OPENBLAS_LIB_DIR");
    if std::env::var_os("CARGO_FEATURE_SDP").is_none() {
        return;
    }
    let mut dirs: Vec<String> = Vec::new();
    if let Ok(dir) = std::env::var("OPENBLAS_LIB_DIR") {
        dirs.push(dir);
    }
    dirs.extend(
        [
            "/usr/lib/x86_64-linux-gnu",
            "/usr/lib/aarch64-linux-gnu",
            "/usr/lib64",
            "/usr/lib",
            "/usr/local/lib",
            "/opt/homebrew/opt/openblas/lib",
            "/usr/local/opt/openblas/lib",
        ]
        .map(String::from),
    );
    let found = dirs.iter().find(|d| {
        ["libopenblas.so", "libopenblas.dylib", "libopenblas.a"]
            .iter()
            .any(|f| Path::new(d).join(f).exists())
    });
    match found {
        // The link itself comes from openblas-src (feature "system"), through clarabel.
        Some(_) => {}
        None => panic!(
            "kinesight-identify (feature `sdp`): the OpenBLAS library was not found in {dirs:?}. \
             Install it (Debian/Ubuntu: `apt-get install libopenblas-dev`, or `cargo xtask install`), \
             set OPENBLAS_LIB_DIR to its folder, or build without the feature \
             (`--no-default-features`)."
        ),
    }
}

//! The command line's build script, shared: it records `git describe` of the checkout
//! the package is built from (STICKSLIP_BUILD), for the provenance of every results
//! directory a run from Python makes.

// Only its `record_build`: the package is a library, and Cargo refuses a link argument
// for binaries from the build script of a package that has none.
#[path = "../../build.rs"]
#[allow(dead_code)]
mod describe;

fn main() {
    describe::record_build();
}

//! The command line's build script, shared: it records `git describe` of the checkout
//! the package is built from (STICKSLIP_BUILD), for the provenance of every results
//! directory a run from Python makes.

#[path = "../../build.rs"]
mod describe;

fn main() {
    describe::main();
}

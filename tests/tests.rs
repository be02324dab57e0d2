//! End-to-end tests of the `stickslip` binary: real study files in, Parquet read back.
//! One test binary (one link step) with a module per area.

mod e2e;

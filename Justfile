# Everyday recipes. `just --list` shows them.

# Build the release binary (and the test build shares its dependencies).
build:
    cargo build --release

# The full test suite: unit tests, the docs/model.md checks, end-to-end tests of the binary.
test:
    cargo test --release

# The two-core smoke study, as CI runs it.
smoke:
    cargo run --release -- run studies/ci-smoke.json --threads 2
    ./target/release/stickslip inspect results/ci-smoke

# The main study: the stick-slip map versus table speed and WOB amplitude.
map:
    cargo run --release -- run studies/table-speed-map.json

# Benchmarks (criterion): the step, set-up and solve; study throughput on 1 and 2 threads,
# through the library's run and through the whole command. BENCHMARKS.md records them.
bench:
    cargo bench -p stickslip-dynamics --bench step
    cargo bench -p stickslip-study --bench throughput
    cargo bench -p stickslip --bench command

# Formatting and lints, as a submission needs them.
check:
    cargo fmt --all -- --check
    cargo clippy --release --all-targets -- -D warnings

# Rerun every committed study into results/ (their READMEs quote these numbers).
results:
    cargo build --release
    for s in studies/*.json; do [ "$s" = studies/ci-smoke.json ] || ./target/release/stickslip run "$s" --force --quiet; done

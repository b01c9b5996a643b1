# rodbox tasks (https://github.com/casey/just)

# run a study: just study friction [--quick]
study name *args:
    cargo run --release -- study {{name}} {{args}}

# the paper, figure by figure: just paper [--quick] [--out DIR] [--slurm …]
paper *args:
    cargo run --release -- paper {{args}}

# the README's test command
test:
    cargo test --workspace

# formatting and lints, as CI
lint:
    cargo fmt --all -- --check
    cargo clippy --workspace --all-targets -- -D warnings
    python3 .ci/msrv.py
    RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

# the Python package: install into target/py-venv and run its pytest suite, as CI
python:
    bash .ci/python.sh

# criterion benches and the peer bed benchmark
bench:
    cargo bench --workspace
    cargo run --release -- bench bed --threads 1

# run one scenario file: just run studies/wall-passive.json
run file *args:
    cargo run --release -- run {{file}} {{args}}

# the LAMMPS comparison (needs lmp)
peer:
    cargo build --release && bash benches/peer/lammps.sh --pairs 3

# blind proof of the diagnosis: the full config takes ~30 min on 2 cores (writes prove.md/json and case_N/ diagnoses); add --quick for the reduced one (~1 min)
prove *args:
    cargo run --release -- prove {{args}}

# diagnose recordings: just diagnose --scenario test.json --recording a.csv --out DIR
diagnose *args:
    cargo run --release -- diagnose {{args}}

# a build for this machine's own CPU (target/wide/release/rodbox; same bits). With 512-bit vectors
# allowed it may gain on an AVX-512 machine — not measured since the pair kernel's explicit 4-lane
# vectors (docs/performance.md, "Build flags"); rustc warns that `prefer-256-bit` is unstable
build-wide:
    RUSTFLAGS="-C target-cpu=native -C target-feature=-prefer-256-bit" cargo build --release --target-dir target/wide

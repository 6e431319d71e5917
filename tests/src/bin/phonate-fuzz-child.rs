//! The `phonate` binary, built inside the tests package so that
//! `tests/tests/fuzz.rs` can run it as a separate process (a panic, an abort
//! or a hang of one case cannot take the test down with it); its `main` is
//! that of `crates/phonate-cli/src/main.rs`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let code = phonate_cli::main_with(&args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(code);
}

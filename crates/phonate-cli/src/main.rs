//! The `phonate` binary: parses the command line and exits with the contract's code (0 ok, 1 failure while running, 2 bad input).
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let code = phonate_cli::main_with(&args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(code);
}

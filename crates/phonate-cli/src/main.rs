fn main() {
    let args: Vec<String> = std::env::args().collect();
    let code = phonate_cli::main_with(&args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(code);
}

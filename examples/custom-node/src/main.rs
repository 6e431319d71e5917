//! `phonate-custom`: the phonate command line with this crate's node kinds
//! linked in; every `phonate` command works, and graphs may use `helmholtz_resonator`.

fn main() {
    // Keeps the crate, and so its typetag/inventory registrations, in the binary.
    phonate_custom_node::link();
    let args: Vec<String> = std::env::args().collect();
    let code = phonate_cli::main_with(&args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(code);
}

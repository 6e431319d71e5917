//! `cargo xtask …`: project chores.

mod bench_peers;

fn main() -> anyhow::Result<()> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("bench-peers") => bench_peers::run(&root),
        _ => {
            eprintln!("usage: cargo xtask bench-peers");
            std::process::exit(2);
        }
    }
}

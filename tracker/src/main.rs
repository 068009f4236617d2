fn main() {
    eprintln!("tracker: the command-line interface is not built yet (issue 3)");
    std::process::exit(2);
}

fn main() {
    eprintln!("viewer: not built yet; see the open issues");
    std::process::exit(2);
}

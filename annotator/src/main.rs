fn main() {
    eprintln!("annotator: not built yet; see the open issues");
    std::process::exit(2);
}

fn main() {
    std::process::exit(unfold::cli::main());
}

//! The `unfold` binary: parses the command line and runs it ([`unfold::cli`]).
//!
//! Imports only `unfold::cli`.
fn main() {
    // Output piped into `head` and the like: end quietly when the reader goes away, as Unix
    // tools do, instead of panicking in `println!` on EPIPE.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Mesa's Vulkan loader prints "XDG_RUNTIME_DIR is invalid or not set" on headless machines
    // when the GPU is probed; give it a private directory when the environment has none.
    // Done first, while the process is still single-threaded.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("unfold-runtime-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            }
            // SAFETY: no other thread exists yet.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
        let code = unfold::cli::main();
        let _ = std::fs::remove_dir(&dir);
        std::process::exit(code);
    }
    std::process::exit(unfold::cli::main());
}

//! One module per command.

pub mod bench;
pub mod forces;
pub mod info;
mod recorded_scene;
pub mod regime;
pub mod replay;
pub mod run;

/// Writes a command's result to stdout. A reader that went away (`cemdem run ... | head`) ends
/// the output quietly, as with other Unix tools, instead of a panic: `run` and `bench` keep
/// SIGPIPE ignored (src/main.rs), and their recordings are finished by the time they print.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        result => Ok(result?),
    }
}

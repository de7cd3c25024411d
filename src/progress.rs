//! Progress on long work: a bar or spinner on stderr when stderr is a terminal,
//! nothing otherwise (a command line then says what took long in one summary line).

use std::io::IsTerminal;

/// A bar of `len` steps drawn by `template` (indicatif's template language), or `None`
/// when stderr is not a terminal.
pub fn bar(len: usize, template: &str) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(len as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    })
}

/// A spinner saying `message`, ticking on its own, or `None` when stderr is not a
/// terminal.
pub fn spinner(message: String) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_message(message);
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    })
}

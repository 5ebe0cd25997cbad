//! A spinner on stderr for work that prints nothing while it runs (the
//! demo's tare, calibration run and classifier training): the step's name,
//! a turning glyph and the seconds so far, redrawn in place ten times a
//! second. Only on a terminal; elsewhere (a log, CI) the step's own result
//! line is all that is printed.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

const FRAMES: [char; 10] = ['⠋', '⠙', '⠹', '⠸', '⠼', '⠴', '⠦', '⠧', '⠇', '⠏'];
const TICK: Duration = Duration::from_millis(100);

/// Spins until dropped; the line is cleared then, so what the step prints
/// next starts on a clean line.
pub struct Spinner {
    done: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Spinner {
    /// Starts spinning with `label` when stderr is a terminal.
    pub fn start(label: &str) -> Self {
        if std::io::stderr().is_terminal() {
            Self::on(label, Box::new(std::io::stderr()))
        } else {
            Self {
                done: Arc::new(AtomicBool::new(true)),
                thread: None,
            }
        }
    }

    /// Spins with `label` on `out`.
    fn on(label: &str, out: Box<dyn Write + Send>) -> Self {
        let done = Arc::new(AtomicBool::new(false));
        let thread = {
            let (done, label) = (done.clone(), label.to_owned());
            std::thread::spawn(move || spin(&label, &done, out))
        };
        Self {
            done,
            thread: Some(thread),
        }
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn spin(label: &str, done: &AtomicBool, mut out: Box<dyn Write + Send>) {
    let start = Instant::now();
    let mut frame = 0;
    while !done.load(Ordering::Relaxed) {
        let _ = write!(
            out,
            "\r\x1b[2K{} {label} ({:.1} s)",
            FRAMES[frame % FRAMES.len()],
            start.elapsed().as_secs_f64()
        );
        let _ = out.flush();
        frame += 1;
        std::thread::sleep(TICK);
    }
    let _ = write!(out, "\r\x1b[2K");
    let _ = out.flush();
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A writer the test reads back.
    #[derive(Clone, Default)]
    struct Screen(Arc<Mutex<Vec<u8>>>);

    impl Write for Screen {
        fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(bytes);
            Ok(bytes.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_spinner_shows_its_label_and_time_then_clears_its_line_when_dropped() {
        let screen = Screen::default();
        let spinner = Spinner::on("training", Box::new(screen.clone()));
        std::thread::sleep(TICK * 3);
        drop(spinner);
        let text = String::from_utf8(screen.0.lock().unwrap().clone()).unwrap();
        assert!(text.starts_with("\r\x1b[2K⠋ training (0.0 s)"), "{text:?}");
        assert!(text.contains("⠙ training ("), "it turns: {text:?}");
        assert!(text.ends_with("\r\x1b[2K"), "the line is cleared: {text:?}");
    }
}

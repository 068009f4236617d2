//! Native open / save dialogs (`rfd`: the XDG desktop portal, else zenity),
//! run on a worker thread so that the window keeps drawing. Where neither is
//! there (a bare X server) the dialog comes back empty and the window says so;
//! the path field beside the buttons always works.

use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, TryRecvError};

/// What a dialog was asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ask {
    Open,
    SaveAs,
}

/// A dialog in flight.
pub struct Dialog {
    pub ask: Ask,
    rx: Receiver<Option<PathBuf>>,
}

impl Dialog {
    /// Shows the dialog, starting in `folder`, suggesting `name` (Save as).
    pub fn start(ask: Ask, folder: PathBuf, name: String) -> Dialog {
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let d = rfd::FileDialog::new()
                .add_filter("character", &["json"])
                .set_directory(&folder);
            let picked = match ask {
                Ask::Open => d.set_title("Open a character").pick_file(),
                Ask::SaveAs => d
                    .set_title("Save the character as")
                    .set_file_name(name)
                    .save_file(),
            };
            let _ = tx.send(picked);
        });
        Dialog { ask, rx }
    }

    /// `Some(answer)` once the dialog is closed (`None` inside: cancelled, or
    /// no dialog could be shown).
    pub fn poll(&self) -> Option<Option<PathBuf>> {
        match self.rx.try_recv() {
            Ok(p) => Some(p),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(None),
        }
    }
}

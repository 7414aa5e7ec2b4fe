//! The egui demo viewer (work in progress: issue 5).
fn main() {
    eprintln!("sao-viewer: not built yet");
}

//! Prints the layout tables that `MESSAGES.md` embeds (run after changing a payload, then
//! paste the output between the markers in `MESSAGES.md`; `tests/layout.rs` checks they match).

fn main() {
    print!("{}", pipeline::layout_markdown());
}

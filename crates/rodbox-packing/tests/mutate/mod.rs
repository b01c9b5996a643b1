//! Random mutations of CSV text for the readers' fuzz-style property tests (shared with the
//! recording readers' tests of rodbox-diagnose, which include this file by path).

#![allow(dead_code)] // each test crate that includes this file uses part of it

use proptest::prelude::*;

/// Snippets that readers must survive: a byte-order mark, non-finite and huge numbers, quotes,
/// line ends, separators, comment marks, signs, spaces, a non-ASCII character.
pub const SNIPPETS: [&str; 14] =
    ["\u{feff}", "NaN", "inf", "-inf", "1e400", "\"", "\r", "\n", ",", "#", "-", " ", "é", "0"];

/// One edit of a text; positions are taken modulo the text's length.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip one bit of one byte.
    FlipBit { at: usize, bit: u8 },
    /// Delete one byte.
    Delete { at: usize },
    /// Insert one of [`SNIPPETS`].
    Insert { at: usize, snippet: usize },
    /// Cut the text.
    Truncate { at: usize },
    /// Write one line twice.
    DuplicateLine { line: usize },
    /// Swap two lines.
    SwapLines { a: usize, b: usize },
}

/// Any mutation.
pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipBit { at, bit }),
        any::<usize>().prop_map(|at| Mutation::Delete { at }),
        (any::<usize>(), 0..SNIPPETS.len()).prop_map(|(at, snippet)| Mutation::Insert { at, snippet }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        any::<usize>().prop_map(|line| Mutation::DuplicateLine { line }),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines { a, b }),
    ]
}

/// The text after the mutations; bytes that are no longer UTF-8 become U+FFFD (a reader gets a
/// `&str`: the file reader refuses invalid UTF-8 before).
pub fn apply(text: &str, mutations: &[Mutation]) -> String {
    let mut b = text.as_bytes().to_vec();
    for m in mutations {
        let n = b.len().max(1);
        match *m {
            Mutation::FlipBit { at, bit } => {
                if !b.is_empty() {
                    b[at % n] ^= 1 << bit;
                }
            }
            Mutation::Delete { at } => {
                if !b.is_empty() {
                    b.remove(at % n);
                }
            }
            Mutation::Insert { at, snippet } => {
                let at = at % (b.len() + 1);
                b.splice(at..at, SNIPPETS[snippet].bytes());
            }
            Mutation::Truncate { at } => b.truncate(at % n),
            Mutation::DuplicateLine { line } => {
                let mut lines = split_lines(&b);
                if !lines.is_empty() {
                    let k = line % lines.len();
                    let l = lines[k].clone();
                    lines.insert(k, l);
                    b = lines.concat();
                }
            }
            Mutation::SwapLines { a, b: c } => {
                let mut lines = split_lines(&b);
                if !lines.is_empty() {
                    let len = lines.len();
                    lines.swap(a % len, c % len);
                    b = lines.concat();
                }
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// Lines with their `\n` (the last one may lack it).
fn split_lines(b: &[u8]) -> Vec<Vec<u8>> {
    b.split_inclusive(|&c| c == b'\n').map(|l| l.to_vec()).collect()
}

/// Edits that must not change what a reader reads.
#[derive(Debug, Clone, Copy)]
pub enum Harmless {
    /// A UTF-8 byte-order mark in front.
    Bom,
    /// `\r\n` line ends.
    Crlf,
    /// Every header cell in double quotes.
    QuoteHeader,
    /// Every cell of every line in double quotes, with a space on each side.
    QuoteAll,
    /// No line end after the last line.
    NoFinalNewline,
}

/// Any harmless edit.
pub fn harmless() -> impl Strategy<Value = Harmless> {
    prop_oneof![
        Just(Harmless::Bom),
        Just(Harmless::Crlf),
        Just(Harmless::QuoteHeader),
        Just(Harmless::QuoteAll),
        Just(Harmless::NoFinalNewline),
    ]
}

/// The text after a harmless edit. Lines that start with `#` are comments and are left alone; the
/// header is the first line that is not a comment.
pub fn apply_harmless(text: &str, h: Harmless) -> String {
    let quote = |l: &str, pad: &str| l.split(',').map(|c| format!("{pad}\"{c}\"{pad}")).collect::<Vec<_>>().join(",");
    match h {
        Harmless::Bom => format!("\u{feff}{text}"),
        Harmless::Crlf => text.replace('\n', "\r\n"),
        Harmless::NoFinalNewline => text.trim_end_matches('\n').to_string(),
        Harmless::QuoteHeader | Harmless::QuoteAll => {
            let mut seen_header = false;
            let mut out = String::new();
            for l in text.lines() {
                if l.starts_with('#') || l.trim().is_empty() {
                    out.push_str(l);
                } else if !seen_header {
                    seen_header = true;
                    out.push_str(&quote(l, ""));
                } else if matches!(h, Harmless::QuoteAll) {
                    out.push_str(&quote(l, " "));
                } else {
                    out.push_str(l);
                }
                out.push('\n');
            }
            out
        }
    }
}

/// Number of lines a text editor shows for `text` (`\n`, `\r\n` and a lone `\r` end a line).
pub fn editor_lines(text: &str) -> usize {
    text.replace("\r\n", "\n").split(['\n', '\r']).count()
}

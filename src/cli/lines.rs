//! Standard-input lines for the streaming commands (`index`, `tree lookup`): one answer per
//! line, whatever the line holds. A line that is not UTF-8, or longer than [`MAX_LINE`] bytes,
//! gets an `error:` answer of its own and the stream goes on; memory stays bounded by
//! [`MAX_LINE`] whatever the input's size.

use std::io::{self, BufRead};

/// The longest line answered, in bytes (without its `\n`); longer lines are skipped to their
/// end and answered with an error.
pub const MAX_LINE: usize = 1 << 20;

/// Calls `answer` with each line of `input` (`\n` or `\r\n` ended; a last line without an end
/// counts), or with the reason a line cannot be read as text. Stops early when `answer`
/// returns `false` (the reader went away). An I/O error of the input itself ends the stream.
pub fn for_each_line(
    mut input: impl BufRead,
    mut answer: impl FnMut(Result<&str, String>) -> bool,
) -> io::Result<()> {
    let mut line = Vec::with_capacity(256);
    loop {
        line.clear();
        let mut too_long = false;
        let mut ended = false;
        let mut read_any = false;
        // Read up to the newline, keeping at most MAX_LINE + 1 bytes.
        while !ended {
            let buf = input.fill_buf()?;
            if buf.is_empty() {
                break;
            }
            read_any = true;
            let (chunk, used) = match buf.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    ended = true;
                    (&buf[..i], i + 1)
                }
                None => (buf, buf.len()),
            };
            let room = (MAX_LINE + 1).saturating_sub(line.len());
            if chunk.len() > room {
                too_long = true;
            }
            line.extend_from_slice(&chunk[..chunk.len().min(room)]);
            input.consume(used);
        }
        if !read_any {
            return Ok(());
        }
        if line.last() == Some(&b'\r') {
            line.pop();
        }
        let go_on = if too_long || line.len() > MAX_LINE {
            answer(Err(format!("the line is longer than {MAX_LINE} bytes")))
        } else {
            match std::str::from_utf8(&line) {
                Ok(text) => answer(Ok(text)),
                Err(e) => answer(Err(format!(
                    "the line is not UTF-8 text (byte {} is invalid)",
                    e.valid_up_to() + 1
                ))),
            }
        };
        if !go_on || !ended {
            return Ok(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answers(input: &[u8]) -> Vec<Result<String, String>> {
        let mut out = Vec::new();
        for_each_line(input, |l| {
            out.push(l.map(str::to_owned));
            true
        })
        .unwrap();
        out
    }

    #[test]
    fn every_line_gets_one_answer_and_bad_ones_do_not_end_the_stream() {
        let a = answers(b"a b\n\xff\xfe\nc\r\nlast");
        assert_eq!(a.len(), 4);
        assert_eq!(a[0].as_deref(), Ok("a b"));
        assert!(a[1].as_ref().unwrap_err().contains("not UTF-8"));
        assert_eq!(a[2].as_deref(), Ok("c"));
        assert_eq!(a[3].as_deref(), Ok("last"));
    }

    #[test]
    fn a_line_past_the_limit_is_an_error_and_the_next_is_answered() {
        let mut input = vec![b'7'; MAX_LINE + 10];
        input.extend_from_slice(b"\nok\n");
        let exact = vec![b'1'; MAX_LINE];
        let mut with_exact = exact.clone();
        with_exact.push(b'\n');
        input.extend_from_slice(&with_exact);
        let a = answers(&input);
        assert_eq!(a.len(), 3);
        assert!(
            a[0].as_ref()
                .unwrap_err()
                .contains(&format!("longer than {MAX_LINE}"))
        );
        assert_eq!(a[1].as_deref(), Ok("ok"));
        assert_eq!(a[2].as_deref().map(str::len), Ok(MAX_LINE));
    }

    #[test]
    fn no_input_gives_no_answer() {
        assert!(answers(b"").is_empty());
        assert_eq!(answers(b"\n").len(), 1);
    }
}

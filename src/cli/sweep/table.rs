//! The rows of `sweep.csv`: one per run, `point,law,<paths>,<metrics>,status,error`.
//! Numbers are written in the shortest form that reads back to the same `f64` (so a resume,
//! or another runner such as a Dask job, can match and reproduce rows exactly); a field with
//! a comma or a quote is quoted, and messages are kept on one line.

/// Shortest round-trip decimal, in exponent form outside [1e-5, 1e15).
pub fn number(v: f64) -> String {
    if v == 0.0 || (1e-5..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn field(text: &str) -> String {
    let one_line = text.replace(['\n', '\r'], " ");
    if one_line.contains([',', '"']) {
        format!("\"{}\"", one_line.replace('"', "\"\""))
    } else {
        one_line
    }
}

/// One CSV line (without its newline).
pub fn line(fields: &[String]) -> String {
    fields.iter().map(|f| field(f)).collect::<Vec<_>>().join(",")
}

/// Splits one CSV line as [`line`] writes it.
pub fn split(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut current = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut at_start = true;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (false, '"') if at_start => quoted = true,
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                current.push('"');
            }
            (true, '"') => {
                quoted = false;
                if !matches!(chars.peek(), None | Some(',')) {
                    return Err("text after a closing quote".into());
                }
            }
            (false, ',') => {
                fields.push(std::mem::take(&mut current));
                at_start = true;
                continue;
            }
            (_, c) => current.push(c),
        }
        at_start = false;
    }
    if quoted {
        return Err("an unterminated quote".into());
    }
    fields.push(current);
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly() {
        for v in [0.0, 1.0, -2.5, 0.1 + 0.2, 1748.0, 1e-4, 9.079e-4, 3.0e-7, 1e300, -1.234e-300, 6.02e23] {
            let text = number(v);
            assert_eq!(text.parse::<f64>().unwrap(), v, "{text}");
            assert!(text.len() < 26, "{text}");
        }
    }

    #[test]
    fn lines_split_back_into_their_fields() {
        let fields: Vec<String> = ["3", "lqr", "1e-4", "", "error", "lqr: diverged at t = 1, \"x\"\nnext"].map(String::from).to_vec();
        let text = line(&fields);
        assert!(!text.contains('\n'));
        let back = split(&text).unwrap();
        assert_eq!(back[..5], fields[..5]);
        assert_eq!(back[5], "lqr: diverged at t = 1, \"x\" next");
        assert!(split("a,\"b").is_err());
    }
}

//! The pbrt-v4 tokenizer: quoted strings, numbers, brackets, bare words (directive names and
//! `true`/`false`) and `#` comments, each token with its line.

/// One token of a pbrt file.
#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    Str(String),
    Num(f64),
    Open,
    Close,
    Word(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    pub tok: Tok,
    /// 1-based line of the token's first character.
    pub line: u32,
}

impl Tok {
    /// How the token reads in an error message.
    pub fn describe(&self) -> String {
        match self {
            Tok::Str(s) => format!("\"{s}\""),
            Tok::Num(n) => format!("{n}"),
            Tok::Open => "'['".into(),
            Tok::Close => "']'".into(),
            Tok::Word(w) => w.clone(),
        }
    }
}

/// Split `text` into tokens; on failure, the line and what is wrong.
pub fn tokenize(text: &str) -> Result<Vec<Token>, (u32, String)> {
    let mut out = Vec::new();
    let mut line = 1u32;
    let mut chars = text.char_indices().peekable();
    while let Some(&(start, c)) = chars.peek() {
        match c {
            '\n' => {
                line += 1;
                chars.next();
            }
            c if c.is_whitespace() => {
                chars.next();
            }
            '#' => {
                while let Some(&(_, c)) = chars.peek() {
                    if c == '\n' {
                        break;
                    }
                    chars.next();
                }
            }
            '[' | ']' => {
                chars.next();
                out.push(Token { tok: if c == '[' { Tok::Open } else { Tok::Close }, line });
            }
            '"' => {
                let first_line = line;
                chars.next();
                let mut s = String::new();
                let mut closed = false;
                while let Some((_, c)) = chars.next() {
                    match c {
                        '"' => {
                            closed = true;
                            break;
                        }
                        '\\' => match chars.next() {
                            Some((_, 'n')) => s.push('\n'),
                            Some((_, 't')) => s.push('\t'),
                            Some((_, c)) => {
                                if c == '\n' {
                                    line += 1;
                                }
                                s.push(c)
                            }
                            None => break,
                        },
                        '\n' => {
                            return Err((first_line, "string not closed before the end of the line".into()));
                        }
                        c => s.push(c),
                    }
                }
                if !closed {
                    return Err((first_line, "string not closed before the end of the file".into()));
                }
                out.push(Token { tok: Tok::Str(s), line: first_line });
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let mut end = start;
                while let Some(&(i, c)) = chars.peek() {
                    if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+' | '_') {
                        end = i + c.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                let word = &text[start..end];
                let v: f64 = word.parse().map_err(|_| (line, format!("'{word}' is not a number")))?;
                if !v.is_finite() {
                    return Err((line, format!("'{word}' is not a finite number")));
                }
                out.push(Token { tok: Tok::Num(v), line });
            }
            c if c.is_alphabetic() || c == '_' => {
                let mut end = start;
                while let Some(&(i, c)) = chars.peek() {
                    if c.is_alphanumeric() || c == '_' {
                        end = i + c.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                out.push(Token { tok: Tok::Word(text[start..end].to_string()), line });
            }
            c => return Err((line, format!("unexpected character '{}'", c.escape_default()))),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<Tok> {
        tokenize(s).unwrap().into_iter().map(|t| t.tok).collect()
    }

    #[test]
    fn tokens_and_lines() {
        let t = tokenize("Shape \"sphere\" # comment \"x\"\n  \"float radius\" [ 2.5 -1e-3 .5 ]\nWorldBegin")
            .unwrap();
        let got: Vec<(Tok, u32)> = t.into_iter().map(|t| (t.tok, t.line)).collect();
        assert_eq!(
            got,
            vec![
                (Tok::Word("Shape".into()), 1),
                (Tok::Str("sphere".into()), 1),
                (Tok::Str("float radius".into()), 2),
                (Tok::Open, 2),
                (Tok::Num(2.5), 2),
                (Tok::Num(-1e-3), 2),
                (Tok::Num(0.5), 2),
                (Tok::Close, 2),
                (Tok::Word("WorldBegin".into()), 3),
            ]
        );
        assert_eq!(toks("\"a\\\"b\" true"), vec![Tok::Str("a\"b".into()), Tok::Word("true".into())]);
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(tokenize("A\n\"open").unwrap_err().0, 2);
        assert_eq!(tokenize("A\nB\n1.2.3").unwrap_err(), (3, "'1.2.3' is not a number".into()));
        assert_eq!(tokenize("@").unwrap_err().0, 1);
        assert!(tokenize("1e999").is_err());
    }
}

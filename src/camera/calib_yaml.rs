//! The YAML subset written by OpenCV's `cv::FileStorage` and by EuRoC/Kalibr `sensor.yaml`:
//! `%YAML:1.0` directives, `---`, `#` comments, nested block mappings (indentation), `!!tags`
//! on mappings (`!!opencv-matrix`), flow sequences `[a, b, …]` that may span lines, block
//! sequences of scalars (`- x`), plain and quoted scalars. Anchors, flow mappings and multi-line
//! scalars are rejected with an error. (serde YAML crates reject `%YAML:1.0` and the OpenCV tags.)

use super::CalibError;

/// A parsed node.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Yaml {
    Scalar(String),
    Seq(Vec<Yaml>),
    Map(YamlMap),
}

/// A block mapping with its optional `!!tag`, keys in file order, each with its line number.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct YamlMap {
    pub tag: Option<String>,
    pub entries: Vec<(String, usize, Yaml)>,
}

impl YamlMap {
    pub fn get(&self, key: &str) -> Option<&Yaml> {
        self.entries
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, _, v)| v)
    }
}

impl Yaml {
    fn kind(&self) -> &'static str {
        match self {
            Yaml::Scalar(_) => "a scalar",
            Yaml::Seq(_) => "a sequence",
            Yaml::Map(_) => "a mapping",
        }
    }

    pub fn as_str(&self, format: &'static str, field: &str) -> Result<&str, CalibError> {
        match self {
            Yaml::Scalar(s) => Ok(s),
            other => Err(CalibError::field(
                format,
                field,
                format!("expected a scalar, found {}", other.kind()),
            )),
        }
    }

    /// A finite number.
    pub fn as_f64(&self, format: &'static str, field: &str) -> Result<f64, CalibError> {
        let s = self.as_str(format, field)?;
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(x) => Err(CalibError::field(
                format,
                field,
                format!("{x} is not a finite number"),
            )),
            Err(_) => Err(CalibError::field(
                format,
                field,
                format!("`{s}` is not a number"),
            )),
        }
    }

    /// A positive integer that fits `u32`.
    pub fn as_positive_u32(&self, format: &'static str, field: &str) -> Result<u32, CalibError> {
        let s = self.as_str(format, field)?;
        s.parse::<u32>().ok().filter(|&n| n > 0).ok_or_else(|| {
            CalibError::field(format, field, format!("`{s}` is not a positive integer"))
        })
    }

    /// A flow or block sequence of `len` finite numbers (`None`: any length).
    pub fn as_f64_seq(
        &self,
        format: &'static str,
        field: &str,
        len: Option<usize>,
    ) -> Result<Vec<f64>, CalibError> {
        let Yaml::Seq(items) = self else {
            return Err(CalibError::field(
                format,
                field,
                format!("expected a sequence [..], found {}", self.kind()),
            ));
        };
        if let Some(n) = len.filter(|&n| n != items.len()) {
            return Err(CalibError::field(
                format,
                field,
                format!("expected {n} numbers, found {}", items.len()),
            ));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, item)| item.as_f64(format, &format!("{field}[{i}]")))
            .collect()
    }
}

/// `map[key]` or an error naming the missing field.
pub(crate) fn require<'a>(
    format: &'static str,
    map: &'a YamlMap,
    key: &str,
) -> Result<&'a Yaml, CalibError> {
    map.get(key)
        .ok_or_else(|| CalibError::field(format, key, "missing"))
}

struct Line<'a> {
    number: usize,
    indent: usize,
    text: &'a str,
}

/// Parses a document whose root is a mapping.
pub(crate) fn parse(format: &'static str, text: &str) -> Result<YamlMap, CalibError> {
    let mut lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let number = i + 1;
        let body = strip_comment(raw).trim_end();
        let trimmed = body.trim_start();
        if trimmed.is_empty() || trimmed.starts_with('%') || trimmed == "---" || trimmed == "..." {
            continue;
        }
        if body[..body.len() - trimmed.len()].contains('\t') {
            return Err(syntax(format, number, "tab in indentation"));
        }
        lines.push(Line {
            number,
            indent: body.len() - trimmed.len(),
            text: trimmed,
        });
    }
    let mut parser = Parser {
        format,
        lines,
        next: 0,
    };
    let Some(first) = parser.lines.first() else {
        return Ok(YamlMap::default());
    };
    let indent = first.indent;
    let root = parser.mapping(indent, None)?;
    if let Some(extra) = parser.lines.get(parser.next) {
        return Err(syntax(format, extra.number, "unexpected indentation"));
    }
    Ok(root)
}

fn syntax(format: &'static str, line: usize, message: impl Into<String>) -> CalibError {
    CalibError::Syntax {
        format,
        line,
        message: message.into(),
    }
}

/// Removes a `#` comment that starts the line or follows whitespace, outside quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut prev_space = true;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '#') if prev_space => return &line[..i],
            _ => {}
        }
        prev_space = c.is_whitespace();
    }
    line
}

struct Parser<'a> {
    format: &'static str,
    lines: Vec<Line<'a>>,
    next: usize,
}

impl Parser<'_> {
    fn mapping(&mut self, indent: usize, tag: Option<String>) -> Result<YamlMap, CalibError> {
        let mut map = YamlMap {
            tag,
            entries: Vec::new(),
        };
        while let Some(line) = self.lines.get(self.next) {
            if line.indent < indent {
                break;
            }
            let (number, text) = (line.number, line.text);
            if line.indent > indent {
                return Err(syntax(self.format, number, "unexpected indentation"));
            }
            if text.starts_with("- ") || text == "-" {
                return Err(syntax(
                    self.format,
                    number,
                    "sequence item where a `key:` was expected",
                ));
            }
            let (key, rest) = split_key(text).ok_or_else(|| {
                syntax(
                    self.format,
                    number,
                    format!("expected `key: value`, found `{text}`"),
                )
            })?;
            if map.get(&key).is_some() {
                return Err(syntax(
                    self.format,
                    number,
                    format!("duplicate key `{key}`"),
                ));
            }
            self.next += 1;
            let value = self.value(indent, number, rest)?;
            map.entries.push((key, number, value));
        }
        Ok(map)
    }

    /// The value after `key:` on line `number` (whose key sits at `indent`).
    fn value(&mut self, indent: usize, number: usize, rest: &str) -> Result<Yaml, CalibError> {
        let (tag, rest) = match rest.strip_prefix("!!") {
            Some(tagged) => {
                let end = tagged.find(char::is_whitespace).unwrap_or(tagged.len());
                (Some(tagged[..end].to_string()), tagged[end..].trim_start())
            }
            None => (None, rest),
        };
        if rest.starts_with('&')
            || rest.starts_with('*')
            || rest.starts_with('{')
            || rest.starts_with('|')
            || rest.starts_with('>')
        {
            return Err(syntax(
                self.format,
                number,
                format!("unsupported YAML construct `{rest}`"),
            ));
        }
        if rest.starts_with('[') {
            return self.flow_sequence(number, rest);
        }
        if !rest.is_empty() {
            return Ok(Yaml::Scalar(unquote(rest)));
        }
        match self.lines.get(self.next) {
            Some(next) if next.text.starts_with('-') && next.indent >= indent => {
                self.block_sequence(next.indent)
            }
            Some(next) if next.indent > indent => {
                let child = next.indent;
                Ok(Yaml::Map(self.mapping(child, tag)?))
            }
            _ => Ok(Yaml::Scalar(String::new())),
        }
    }

    fn block_sequence(&mut self, indent: usize) -> Result<Yaml, CalibError> {
        let mut items = Vec::new();
        while let Some(line) = self.lines.get(self.next) {
            if line.indent != indent || !(line.text.starts_with("- ") || line.text == "-") {
                break;
            }
            let (number, item) = (line.number, line.text[1..].trim_start());
            if split_key(item).is_some() || item.is_empty() {
                return Err(syntax(
                    self.format,
                    number,
                    "only scalar or `[..]` sequence items are supported",
                ));
            }
            self.next += 1;
            items.push(if item.starts_with('[') {
                self.flow_sequence(number, item)?
            } else {
                Yaml::Scalar(unquote(item))
            });
        }
        Ok(Yaml::Seq(items))
    }

    /// A `[ … ]` starting on line `number`, continued on the following lines until it closes.
    fn flow_sequence(&mut self, number: usize, first: &str) -> Result<Yaml, CalibError> {
        let mut text = first.to_string();
        while bracket_depth(&text) > 0 {
            let Some(line) = self.lines.get(self.next) else {
                return Err(syntax(self.format, number, "unclosed `[`"));
            };
            text.push(' ');
            text.push_str(line.text);
            self.next += 1;
        }
        let mut chars = text.chars().peekable();
        let seq = flow_items(&mut chars).map_err(|m| syntax(self.format, number, m))?;
        let trailing: String = chars.collect();
        if !trailing.trim().is_empty() {
            return Err(syntax(
                self.format,
                number,
                format!("text after `]`: `{}`", trailing.trim()),
            ));
        }
        Ok(seq)
    }
}

/// Splits `key: rest` (a colon followed by whitespace or the end of the line).
fn split_key(text: &str) -> Option<(String, &str)> {
    let bytes = text.as_bytes();
    let colon = (0..bytes.len())
        .find(|&i| bytes[i] == b':' && bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace()))?;
    let key = unquote(text[..colon].trim());
    (!key.is_empty() && !key.starts_with('[')).then(|| (key, text[colon + 1..].trim()))
}

fn bracket_depth(text: &str) -> i64 {
    text.chars().fold(0, |d, c| match c {
        '[' => d + 1,
        ']' => d - 1,
        _ => d,
    })
}

fn flow_items(chars: &mut std::iter::Peekable<std::str::Chars<'_>>) -> Result<Yaml, String> {
    if chars.next() != Some('[') {
        return Err("expected `[`".into());
    }
    let mut items = Vec::new();
    let mut current = String::new();
    loop {
        match chars.peek().copied() {
            None => return Err("unclosed `[`".into()),
            Some('[') => {
                if !current.trim().is_empty() {
                    return Err(format!("unexpected `[` after `{}`", current.trim()));
                }
                items.push(flow_items(chars)?);
                current.clear();
                skip_to_separator(chars)?;
                continue;
            }
            Some(c @ (',' | ']')) => {
                chars.next();
                let item = current.trim();
                if !item.is_empty() {
                    items.push(Yaml::Scalar(unquote(item)));
                } else if c == ',' {
                    return Err("empty item in `[..]`".into());
                }
                current.clear();
                if c == ']' {
                    return Ok(Yaml::Seq(items));
                }
            }
            Some(c) => {
                chars.next();
                current.push(c);
            }
        }
    }
}

/// After a nested `[..]`: skip spaces, consume a `,` if present, leave a `]` for the caller.
fn skip_to_separator(chars: &mut std::iter::Peekable<std::str::Chars<'_>>) -> Result<(), String> {
    while chars.peek().is_some_and(|c| c.is_whitespace()) {
        chars.next();
    }
    match chars.peek() {
        Some(',') => {
            chars.next();
            Ok(())
        }
        Some(']') => Ok(()),
        Some(c) => Err(format!("unexpected `{c}` after `]`")),
        None => Err("unclosed `[`".into()),
    }
}

fn unquote(text: &str) -> String {
    let t = text.trim();
    for q in ['"', '\''] {
        if t.len() >= 2 && t.starts_with(q) && t.ends_with(q) {
            return t[1..t.len() - 1].to_string();
        }
    }
    t.to_string()
}

#[cfg(test)]
mod tests;

//! Parameter paths as `fbrms defaults` prints the fields (`system.links[2].mass`,
//! `gains.energy_gain[0]`), read and written in the JSON form of `RunParams`, so that any
//! number field (fields added later included) is sweepable without a change here.

use serde_json::Value;

#[derive(Debug, Clone, PartialEq)]
enum Segment {
    Field(String),
    Index(usize),
}

/// A parsed path, with its text as the user wrote it.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamPath {
    pub text: String,
    segments: Vec<Segment>,
}

fn describe(v: &Value) -> String {
    match v {
        Value::Object(m) => format!("an object with fields {}", m.keys().map(String::as_str).collect::<Vec<_>>().join(", ")),
        Value::Array(a) => format!("a list of {} entries", a.len()),
        Value::String(_) => "a string".into(),
        Value::Bool(_) => "a boolean".into(),
        Value::Null => "null".into(),
        Value::Number(_) => "a number".into(),
    }
}

impl ParamPath {
    /// `name(.name|[index])*`, names of letters, digits and `_`.
    pub fn parse(text: &str) -> Result<ParamPath, String> {
        let bad = |why: &str| format!("parameter path `{text}`: {why} (write it as `fbrms defaults` prints the fields, e.g. `system.links[2].mass`)");
        let mut segments = Vec::new();
        let mut rest = text;
        loop {
            let end = rest.find(['.', '[']).unwrap_or(rest.len());
            let name = &rest[..end];
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(bad("expected a field name"));
            }
            segments.push(Segment::Field(name.to_string()));
            rest = &rest[end..];
            while let Some(after) = rest.strip_prefix('[') {
                let close = after.find(']').ok_or_else(|| bad("`[` without `]`"))?;
                let index = after[..close].parse::<usize>().map_err(|_| bad("an index must be a whole number"))?;
                segments.push(Segment::Index(index));
                rest = &after[close + 1..];
            }
            match rest.strip_prefix('.') {
                Some(after) => rest = after,
                None if rest.is_empty() => break,
                None => return Err(bad("unexpected characters")),
            }
        }
        Ok(ParamPath { text: text.to_string(), segments })
    }

    /// The text of the first `n` segments, for messages.
    fn prefix(&self, n: usize) -> String {
        let mut out = String::new();
        for s in &self.segments[..n] {
            match s {
                Segment::Field(name) if out.is_empty() => out.push_str(name),
                Segment::Field(name) => {
                    out.push('.');
                    out.push_str(name);
                }
                Segment::Index(i) => out.push_str(&format!("[{i}]")),
            }
        }
        out
    }

    fn walk<'a>(&self, root: &'a mut Value) -> Result<&'a mut Value, String> {
        let mut v = root;
        for (n, s) in self.segments.iter().enumerate() {
            let here = if n == 0 { "the parameters".to_string() } else { format!("`{}`", self.prefix(n)) };
            let what = describe(v);
            v = match (s, v) {
                (Segment::Field(name), Value::Object(m)) => {
                    let fields = m.keys().map(String::as_str).collect::<Vec<_>>().join(", ");
                    m.get_mut(name).ok_or_else(|| format!("unknown parameter path `{}`: {here} has no field `{name}` (its fields: {fields})", self.text))?
                }
                (Segment::Index(i), Value::Array(a)) => {
                    let len = a.len();
                    a.get_mut(*i).ok_or_else(|| format!("parameter path `{}`: index {i} is past the end of {here}, which has {len} entries", self.text))?
                }
                (Segment::Field(name), _) => return Err(format!("parameter path `{}`: {here} is {what}, it has no field `{name}`", self.text)),
                (Segment::Index(i), _) => return Err(format!("parameter path `{}`: {here} is {what}, it cannot be indexed with [{i}]", self.text)),
            };
        }
        match v {
            Value::Number(_) => Ok(v),
            Value::Array(a) if a.iter().all(Value::is_number) => {
                Err(format!("parameter path `{}` is a list of {} numbers, not one number: name one entry, e.g. `{}[0]`", self.text, a.len(), self.text))
            }
            other => Err(format!("parameter path `{}` is {}, not a number", self.text, describe(other))),
        }
    }

    /// Checks that the path names one number in `params`.
    pub fn check(&self, params: &Value) -> Result<(), String> {
        self.walk(&mut params.clone()).map(|_| ())
    }

    /// Sets the number the path names.
    pub fn set(&self, params: &mut Value, value: f64) -> Result<(), String> {
        let number = serde_json::Number::from_f64(value).ok_or_else(|| format!("`{}`: {value} is not a finite number", self.text))?;
        *self.walk(params)? = Value::Number(number);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fbrms::RunParams;

    fn defaults() -> Value {
        serde_json::to_value(RunParams::default()).unwrap()
    }

    #[test]
    fn sets_nested_fields_and_entries() {
        let mut v = defaults();
        ParamPath::parse("system.links[2].mass").unwrap().set(&mut v, 420.0).unwrap();
        ParamPath::parse("gains.energy_gain[0]").unwrap().set(&mut v, 7.0).unwrap();
        ParamPath::parse("duration").unwrap().set(&mut v, 3.0).unwrap();
        let p: RunParams = serde_json::from_value(v).unwrap();
        assert_eq!((p.system.links[2].mass, p.gains.energy_gain[0], p.duration), (420.0, 7.0, 3.0));
        assert_eq!(p.system.links[1], RunParams::default().system.links[1]);
    }

    #[test]
    fn refuses_unknown_paths_and_wrong_types_with_the_reason() {
        let v = defaults();
        let err = |t: &str| ParamPath::parse(t).and_then(|p| p.check(&v)).unwrap_err();
        assert!(err("system.linkz[2].mass").contains("has no field `linkz`"), "{}", err("system.linkz[2].mass"));
        assert!(err("system.links[9].mass").contains("index 9 is past the end of `system.links`, which has 3 entries"));
        assert!(err("gains.energy_gain").contains("list of 3 numbers"));
        assert!(err("gains").contains("an object"));
        assert!(err("gains.kp[0]").contains("cannot be indexed"));
        assert!(err("gains..kp").contains("expected a field name"));
        assert!(err("gains.kp[x]").contains("whole number"));
    }
}

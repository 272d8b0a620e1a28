//! pbrt parameter lists (`"float radius" [ 2 ]`): typed look-ups that remember which
//! parameters were read, so that any parameter left over is reported instead of ignored.

use std::cell::Cell;

/// The values of one parameter, all of one kind.
#[derive(Clone, Debug, PartialEq)]
pub enum Vals {
    Nums(Vec<f64>),
    Strs(Vec<String>),
    Bools(Vec<bool>),
}

#[derive(Debug)]
pub struct Param {
    /// The declared type (`float`, `rgb`, `point3`, ...).
    pub ty: String,
    pub name: String,
    pub vals: Vals,
    pub line: u32,
    used: Cell<bool>,
}

impl Param {
    pub fn new(ty: String, name: String, vals: Vals, line: u32) -> Self {
        Param { ty, name, vals, line, used: Cell::new(false) }
    }

    /// `"type name"`, as written in the file.
    pub fn decl(&self) -> String {
        format!("\"{} {}\"", self.ty, self.name)
    }

    pub fn nums(&self) -> Option<&[f64]> {
        match &self.vals {
            Vals::Nums(v) => Some(v),
            _ => None,
        }
    }

    pub fn strs(&self) -> Option<&[String]> {
        match &self.vals {
            Vals::Strs(v) => Some(v),
            _ => None,
        }
    }

    pub fn len(&self) -> usize {
        match &self.vals {
            Vals::Nums(v) => v.len(),
            Vals::Strs(v) => v.len(),
            Vals::Bools(v) => v.len(),
        }
    }
}

/// An error about a parameter: its line and the message.
pub type ParamError = (u32, String);

/// The parameters of one directive.
#[derive(Debug, Default)]
pub struct Params {
    pub list: Vec<Param>,
}

/// Parameter types that hold numbers, and the names pbrt-v3 used for them.
fn canonical(ty: &str) -> &str {
    match ty {
        "point" => "point3",
        "normal3" => "normal",
        "vector" => "vector3",
        "color" => "rgb",
        other => other,
    }
}

impl Params {
    /// The parameter called `name`, marked as read.
    pub fn get(&self, name: &str) -> Option<&Param> {
        let p = self.list.iter().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    /// Whether a parameter called `name` is given (without marking it read).
    pub fn has(&self, name: &str) -> bool {
        self.list.iter().any(|p| p.name == name)
    }

    /// Mark parameters as read without using them (they do not change the image).
    pub fn ignore(&self, names: &[&str]) {
        for p in &self.list {
            if names.contains(&p.name.as_str()) {
                p.used.set(true);
            }
        }
    }

    /// Mark every parameter as read.
    pub fn ignore_all(&self) {
        for p in &self.list {
            p.used.set(true);
        }
    }

    /// The first parameter nobody read, if any.
    pub fn unused(&self) -> Option<&Param> {
        self.list.iter().find(|p| !p.used.get())
    }

    fn typed(&self, name: &str, types: &[&str]) -> Result<Option<&Param>, ParamError> {
        let Some(p) = self.get(name) else { return Ok(None) };
        if !types.contains(&canonical(&p.ty)) {
            return Err((p.line, format!("{}: expected type {}", p.decl(), types.join(" or "))));
        }
        Ok(Some(p))
    }

    fn one_num(&self, name: &str, types: &[&str]) -> Result<Option<(f64, &Param)>, ParamError> {
        let Some(p) = self.typed(name, types)? else { return Ok(None) };
        match p.nums() {
            Some([v]) => Ok(Some((*v, p))),
            _ => Err((p.line, format!("{}: expected one number", p.decl()))),
        }
    }

    pub fn float(&self, name: &str, default: f64) -> Result<f64, ParamError> {
        Ok(self.one_num(name, &["float"])?.map_or(default, |v| v.0))
    }

    pub fn float_opt(&self, name: &str) -> Result<Option<f64>, ParamError> {
        Ok(self.one_num(name, &["float"])?.map(|v| v.0))
    }

    pub fn int(&self, name: &str, default: i64) -> Result<i64, ParamError> {
        match self.one_num(name, &["integer"])? {
            None => Ok(default),
            Some((v, _)) if v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(v as i64),
            Some((_, p)) => Err((p.line, format!("{}: expected an integer", p.decl()))),
        }
    }

    pub fn bool(&self, name: &str, default: bool) -> Result<bool, ParamError> {
        let Some(p) = self.typed(name, &["bool"])? else { return Ok(default) };
        match &p.vals {
            Vals::Bools(v) if v.len() == 1 => Ok(v[0]),
            Vals::Strs(v) if v.len() == 1 && (v[0] == "true" || v[0] == "false") => Ok(v[0] == "true"),
            _ => Err((p.line, format!("{}: expected true or false", p.decl()))),
        }
    }

    pub fn string(&self, name: &str) -> Result<Option<String>, ParamError> {
        let Some(p) = self.typed(name, &["string"])? else { return Ok(None) };
        match p.strs() {
            Some([s]) => Ok(Some(s.clone())),
            _ => Err((p.line, format!("{}: expected one string", p.decl()))),
        }
    }

    /// All numbers of a parameter of one of `types`, in groups of `group` (3 for points).
    pub fn nums(&self, name: &str, types: &[&str], group: usize) -> Result<Option<Vec<f64>>, ParamError> {
        let Some(p) = self.typed(name, types)? else { return Ok(None) };
        match p.nums() {
            Some(v) if v.len() % group == 0 => Ok(Some(v.to_vec())),
            Some(v) => {
                Err((p.line, format!("{}: {} values is not a multiple of {group}", p.decl(), v.len())))
            }
            None if p.len() == 0 => Ok(Some(vec![])),
            None => Err((p.line, format!("{}: expected numbers", p.decl()))),
        }
    }

    /// Integers (vertex indices).
    pub fn ints(&self, name: &str) -> Result<Option<Vec<i64>>, ParamError> {
        let Some(v) = self.nums(name, &["integer"], 1)? else { return Ok(None) };
        let p = self.get(name).expect("just read");
        v.iter()
            .map(|&x| {
                if x.fract() == 0.0 && x.abs() < 9.0e15 {
                    Ok(x as i64)
                } else {
                    Err((p.line, format!("{}: {x} is not an integer", p.decl())))
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// One 3-vector (`point3 from`, `vector3 to`...).
    pub fn vec3(&self, name: &str, types: &[&str], default: [f64; 3]) -> Result<[f64; 3], ParamError> {
        let Some(p) = self.typed(name, types)? else { return Ok(default) };
        match p.nums() {
            Some(&[a, b, c]) => Ok([a, b, c]),
            _ => Err((p.line, format!("{}: expected 3 numbers", p.decl()))),
        }
    }
}

//! Parameter lists as scene files give them: typed, named values looked up by name. The
//! loaders fill them; the settings and builders read them.

/// One parameter value list from a scene file, e.g. `"float fov" [ 45 ]`.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Numbers(Vec<f64>),
    Strings(Vec<String>),
    Bools(Vec<bool>),
}

/// A typed, named parameter: `"type name" value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub ty: String,
    pub name: String,
    pub value: ParamValue,
}

impl Param {
    /// The value as numbers (`None` for strings and bools).
    pub fn numbers(&self) -> Option<&[f64]> {
        match &self.value {
            ParamValue::Numbers(v) => Some(v),
            _ => None,
        }
    }
    /// The first number.
    pub fn float(&self) -> Option<f64> {
        self.numbers().and_then(|v| v.first().copied())
    }
    /// The first string.
    pub fn string(&self) -> Option<&str> {
        match &self.value {
            ParamValue::Strings(v) => v.first().map(|s| s.as_str()),
            _ => None,
        }
    }
    /// The first bool (a string "true" reads as true).
    pub fn bool(&self) -> Option<bool> {
        match &self.value {
            ParamValue::Bools(v) => v.first().copied(),
            ParamValue::Strings(v) => v.first().map(|s| s == "true"),
            _ => None,
        }
    }
}

/// The parameters of one directive, looked up by name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamList(pub Vec<Param>);

impl ParamList {
    pub fn get(&self, name: &str) -> Option<&Param> {
        self.0.iter().find(|p| p.name == name)
    }
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        self.get(name)?.numbers()
    }
    pub fn float(&self, name: &str) -> Option<f64> {
        self.get(name)?.float()
    }
    pub fn string(&self, name: &str) -> Option<&str> {
        self.get(name)?.string()
    }
    pub fn bool(&self, name: &str) -> Option<bool> {
        self.get(name)?.bool()
    }
}

impl crate::fingerprint::Fingerprint for ParamList {
    fn fingerprint(&self, h: &mut crate::fingerprint::Fnv64) {
        h.u64(self.0.len() as u64);
        for p in &self.0 {
            h.str(&p.ty).str(&p.name);
            match &p.value {
                ParamValue::Numbers(v) => {
                    h.u64(0).u64(v.len() as u64);
                    v.iter().for_each(|x| {
                        h.u64(x.to_bits());
                    });
                }
                ParamValue::Strings(v) => {
                    h.u64(1).of(v);
                }
                ParamValue::Bools(v) => {
                    h.u64(2).u64(v.len() as u64);
                    v.iter().for_each(|b| {
                        h.u64(*b as u64);
                    });
                }
            }
        }
    }
}

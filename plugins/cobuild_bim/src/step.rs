//! Writing ISO 10303-21 (STEP) text: string and real literals and GlobalIds,
//! for the generated sites ([`crate::generate`]) and the progress written
//! back into a model ([`crate::progress`]).

use std::fmt::Write as _;

/// A STEP string literal (ISO 10303-21 escapes: `''`, `\\`, and `\X2\…\X0\`
/// for what is not printable ASCII).
pub fn text(s: &str) -> String {
    let mut out = String::from("'");
    for c in s.chars() {
        match c {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            _ => {
                // \X2\ with UTF-16 code units, hex, upper case.
                let mut buf = [0u16; 2];
                out.push_str("\\X2\\");
                for u in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "{u:04X}");
                }
                out.push_str("\\X0\\");
            }
        }
    }
    out.push('\'');
    out
}

/// A STEP real: always with a decimal point, no exponent for our magnitudes.
pub fn real(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0."
    let mut s = format!("{v:.6}");
    while s.ends_with('0') {
        s.pop();
    }
    s
}

/// IFC's base-64 alphabet for GlobalIds.
const GUID_CHARS: &[u8; 64] =
    b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";

/// A 128-bit value as an IFC GlobalId (22 characters).
pub fn encode_guid(v: u128) -> String {
    let mut out = [0u8; 22];
    let mut n = v;
    for slot in out.iter_mut().rev() {
        *slot = GUID_CHARS[(n & 63) as usize];
        n >>= 6;
    }
    String::from_utf8(out.to_vec()).expect("ascii")
}

/// FNV-1a, 64 bits: stable across platforms and Rust versions.
pub fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64 ^ seed;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A GlobalId made from `seed`: the same seed, the same id (a re-export of
/// the same work gives the same file).
pub fn guid_of(seed: &str) -> String {
    let hi = fnv1a(0, seed.as_bytes()) as u128;
    let lo = fnv1a(0x9e37_79b9_7f4a_7c15, seed.as_bytes()) as u128;
    encode_guid(hi << 64 | lo)
}

/// An IFC4 file being written: entities numbered in order, GlobalIds
/// derived from the file's name and a key (the same input, the same file).
pub(crate) struct StepWriter {
    name: String,
    next: u32,
    body: String,
}

impl StepWriter {
    pub(crate) fn new(name: &str) -> Self {
        StepWriter {
            name: name.to_string(),
            next: 1,
            body: String::new(),
        }
    }

    pub(crate) fn add(&mut self, entity: String) -> u32 {
        let id = self.next;
        self.next += 1;
        let _ = writeln!(self.body, "#{id}={entity};");
        id
    }

    pub(crate) fn guid(&self, key: &str) -> String {
        guid_of(&format!("{}/{key}", self.name))
    }

    pub(crate) fn point3(&mut self, p: [f64; 3]) -> u32 {
        self.add(format!(
            "IFCCARTESIANPOINT(({},{},{}))",
            real(p[0]),
            real(p[1]),
            real(p[2])
        ))
    }

    pub(crate) fn direction(&mut self, d: [f64; 3]) -> u32 {
        self.add(format!(
            "IFCDIRECTION(({},{},{}))",
            real(d[0]),
            real(d[1]),
            real(d[2])
        ))
    }

    pub(crate) fn placement(&mut self, rel_to: Option<u32>, at: [f64; 3], x_axis: Option<[f64; 3]>) -> u32 {
        let p = self.point3(at);
        let axes = match x_axis {
            Some(x) => {
                let z = self.direction([0.0, 0.0, 1.0]);
                let x = self.direction(x);
                format!("#{z},#{x}")
            }
            None => "$,$".into(),
        };
        let a = self.add(format!("IFCAXIS2PLACEMENT3D(#{p},{axes})"));
        let rel = rel_to.map_or("$".to_string(), |r| format!("#{r}"));
        self.add(format!("IFCLOCALPLACEMENT({rel},#{a})"))
    }

    /// A box: a `size[0]` × `size[1]` rectangle centred at `centre` in the
    /// element's XY plane, extruded up from `z0` by `height`.
    pub(crate) fn block(&mut self, centre: [f64; 2], size: [f64; 2], z0: f64, height: f64) -> u32 {
        let c = self.add(format!(
            "IFCCARTESIANPOINT(({},{}))",
            real(centre[0]),
            real(centre[1])
        ));
        let p2 = self.add(format!("IFCAXIS2PLACEMENT2D(#{c},$)"));
        let profile = self.add(format!(
            "IFCRECTANGLEPROFILEDEF(.AREA.,$,#{p2},{},{})",
            real(size[0]),
            real(size[1])
        ));
        let base = self.point3([0.0, 0.0, z0]);
        let pos = self.add(format!("IFCAXIS2PLACEMENT3D(#{base},$,$)"));
        let up = self.direction([0.0, 0.0, 1.0]);
        self.add(format!(
            "IFCEXTRUDEDAREASOLID(#{profile},#{pos},#{up},{})",
            real(height)
        ))
    }

    /// A styled swept solid as an element's body: its shape representation and
    /// its product definition shape.
    pub(crate) fn body(&mut self, context: u32, solid: u32, style: u32) -> (u32, u32) {
        self.style(solid, style);
        let shape = self.add(format!(
            "IFCSHAPEREPRESENTATION(#{context},'Body','SweptSolid',(#{solid}))"
        ));
        let pds = self.add(format!("IFCPRODUCTDEFINITIONSHAPE($,$,(#{shape}))"));
        (shape, pds)
    }

    pub(crate) fn surface_style(&mut self, name: &str, rgb: [f64; 3]) -> u32 {
        let colour = self.add(format!(
            "IFCCOLOURRGB($,{},{},{})",
            real(rgb[0]),
            real(rgb[1]),
            real(rgb[2])
        ));
        let shading = self.add(format!("IFCSURFACESTYLESHADING(#{colour},0.)"));
        self.add(format!(
            "IFCSURFACESTYLE({},.BOTH.,(#{shading}))",
            text(name)
        ))
    }

    pub(crate) fn style(&mut self, item: u32, style: u32) {
        self.add(format!("IFCSTYLEDITEM(#{item},(#{style}),$)"));
    }

    pub(crate) fn aggregate(&mut self, key: &str, whole: u32, parts: &[u32]) {
        let parts = parts.iter().map(|p| format!("#{p}")).collect::<Vec<_>>().join(",");
        let g = self.guid(&format!("aggregates/{key}"));
        self.add(format!("IFCRELAGGREGATES('{g}',$,$,$,#{whole},({parts}))"));
    }

    pub(crate) fn associate_material(&mut self, key: &str, elements: &[u32], material: u32) {
        let els = elements.iter().map(|p| format!("#{p}")).collect::<Vec<_>>().join(",");
        let g = self.guid(&format!("material/{key}"));
        self.add(format!(
            "IFCRELASSOCIATESMATERIAL('{g}',$,$,$,({els}),#{material})"
        ));
    }

    pub(crate) fn pset(&mut self, name: &str, props: &[(&str, String)]) -> u32 {
        let ids: Vec<u32> = props
            .iter()
            .map(|(n, v)| self.add(format!("IFCPROPERTYSINGLEVALUE({},$,{v},$)", text(n))))
            .collect();
        let list = ids.iter().map(|p| format!("#{p}")).collect::<Vec<_>>().join(",");
        let g = self.guid(&format!("pset/{name}/{}", self.next));
        self.add(format!("IFCPROPERTYSET('{g}',$,{},$,({list}))", text(name)))
    }

    pub(crate) fn quantities(&mut self, name: &str, qs: &[(&str, f64)]) -> u32 {
        let ids: Vec<u32> = qs
            .iter()
            .map(|(n, v)| {
                let entity = if *n == "GrossArea" {
                    "IFCQUANTITYAREA"
                } else {
                    "IFCQUANTITYLENGTH"
                };
                self.add(format!("{entity}({},$,$,{},$)", text(n), real(*v)))
            })
            .collect();
        let list = ids.iter().map(|p| format!("#{p}")).collect::<Vec<_>>().join(",");
        let g = self.guid(&format!("qto/{name}/{}", self.next));
        self.add(format!(
            "IFCELEMENTQUANTITY('{g}',$,{},$,$,({list}))",
            text(name)
        ))
    }

    pub(crate) fn define(&mut self, key: &str, elements: &[u32], definition: u32) {
        let els = elements.iter().map(|p| format!("#{p}")).collect::<Vec<_>>().join(",");
        let g = self.guid(&format!("defines/{key}"));
        self.add(format!(
            "IFCRELDEFINESBYPROPERTIES('{g}',$,$,$,({els}),#{definition})"
        ));
    }

    pub(crate) fn finish(self) -> String {
        let mut out = String::new();
        out.push_str("ISO-10303-21;\nHEADER;\n");
        out.push_str("FILE_DESCRIPTION(('ViewDefinition [ReferenceView_V1.2]'),'2;1');\n");
        let _ = writeln!(
            out,
            "FILE_NAME({},'2026-01-01T00:00:00',('Cobuild'),('Cobuild'),'cobuild_bim generator','cobuild','');",
            text(&format!("{}.ifc", self.name)),
        );
        out.push_str("FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n");
        out.push_str(&self.body);
        out.push_str("ENDSEC;\nEND-ISO-10303-21;\n");
        out
    }
}

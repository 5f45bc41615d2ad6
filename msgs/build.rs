//! Generates the Rust message types from the ROS 2 `.msg` files, so that they cannot drift:
//!
//! * `msg/*.msg`                    → package `formation_msgs`  → `$OUT_DIR/formation_msgs.rs`
//! * `std_defs/<pkg>/<Type>.msg`    → standard package `<pkg>`  → `$OUT_DIR/<pkg>.rs`
//! * `$OUT_DIR/all_types.rs`: the list of every (package, name).
//! * `action/<Name>.action`         → `$OUT_DIR/formation_msgs_action.rs`: its three parts (split
//!   at `---`) as the structs `<Name>Goal`, `<Name>Result`, `<Name>Feedback` (ros2-client builds
//!   the action's services and topics from them).
//!
//! The supported `.msg` subset: primitive types (bool, byte, char, int8..uint64, float32, float64,
//! string, bounded `string<=N`), fixed arrays `T[N]` (N ≤ 4096; above 32 through `serde_big_array`), unbounded `T[]` and bounded `T[<=N]`
//! arrays, nested `pkg/Type` (or `pkg/msg/Type`) and same-package `Type`, constants
//! `TYPE NAME=value`, default values `TYPE name value`, and `#` comments. Anything else is a build
//! error naming the file and line.
//!
//! Field order is kept (CDR is positional). A message without fields gets ROS's
//! `uint8 structure_needs_at_least_one_member`, as rosidl does.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

const OWN_PACKAGE: &str = "formation_msgs";
/// The largest fixed array size (`float64[36]` covariances need more than serde's 32).
const MAX_FIXED: usize = 4096;
/// Above this size a fixed array needs `serde_big_array` and a hand-written `Default` (serde and
/// `Default` are implemented for arrays up to 32 elements).
const SERDE_ARRAY_MAX: usize = 32;
/// The package key of action parts (a name no message package has).
const ACTION_KEY: &str = "formation_msgs::action";

#[derive(Clone, Copy, Debug, PartialEq)]
enum Prim {
    Bool,
    Byte,
    Char,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Prim {
    fn parse(s: &str) -> Option<Prim> {
        Some(match s {
            "bool" => Prim::Bool,
            "byte" => Prim::Byte,
            "char" => Prim::Char,
            "int8" => Prim::I8,
            "uint8" => Prim::U8,
            "int16" => Prim::I16,
            "uint16" => Prim::U16,
            "int32" => Prim::I32,
            "uint32" => Prim::U32,
            "int64" => Prim::I64,
            "uint64" => Prim::U64,
            "float32" => Prim::F32,
            "float64" => Prim::F64,
            _ => return None,
        })
    }

    fn rust(self) -> &'static str {
        match self {
            Prim::Bool => "bool",
            // ROS 2 maps both `byte` (IDL octet) and `char` (IDL uint8) to one unsigned byte.
            Prim::Byte | Prim::Char | Prim::U8 => "u8",
            Prim::I8 => "i8",
            Prim::I16 => "i16",
            Prim::U16 => "u16",
            Prim::I32 => "i32",
            Prim::U32 => "u32",
            Prim::I64 => "i64",
            Prim::U64 => "u64",
            Prim::F32 => "f32",
            Prim::F64 => "f64",
        }
    }

    fn int_range(self) -> Option<(i128, i128)> {
        Some(match self {
            Prim::Byte | Prim::Char | Prim::U8 => (0, u8::MAX as i128),
            Prim::I8 => (i8::MIN as i128, i8::MAX as i128),
            Prim::I16 => (i16::MIN as i128, i16::MAX as i128),
            Prim::U16 => (0, u16::MAX as i128),
            Prim::I32 => (i32::MIN as i128, i32::MAX as i128),
            Prim::U32 => (0, u32::MAX as i128),
            Prim::I64 => (i64::MIN as i128, i64::MAX as i128),
            Prim::U64 => (0, u64::MAX as i128),
            _ => return None,
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Base {
    Prim(Prim),
    /// `string` or `string<=N` (same wire format).
    Str,
    Nested {
        pkg: String,
        name: String,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Arr {
    Scalar,
    Fixed(usize),
    /// `T[]` or `T[<=N]` (same wire format).
    Seq,
}

#[derive(Clone, Debug)]
struct Field {
    base: Base,
    arr: Arr,
    name: String,
    default: Option<String>,
    doc: Vec<String>,
}

#[derive(Clone, Debug)]
struct Const {
    base: Base,
    name: String,
    value: String,
    doc: Vec<String>,
}

#[derive(Clone, Debug)]
struct MsgDef {
    pkg: String,
    name: String,
    doc: Vec<String>,
    fields: Vec<Field>,
    consts: Vec<Const>,
}

struct Ctx<'a> {
    file: &'a Path,
    line: usize,
}

impl Ctx<'_> {
    fn fail(&self, msg: impl std::fmt::Display) -> ! {
        panic!("{}:{}: {}", self.file.display(), self.line, msg)
    }
}

/// Splits off a `#` comment that is not inside a quoted string.
fn split_comment(line: &str) -> (&str, Option<&str>) {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' => return (&line[..i], Some(&line[i + 1..])),
            None => {}
        }
    }
    (line, None)
}

fn is_snake(s: &str) -> bool {
    let mut ch = s.chars();
    matches!(ch.next(), Some('a'..='z'))
        && ch.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !s.contains("__")
        && !s.ends_with('_')
}

fn is_upper(s: &str) -> bool {
    let mut ch = s.chars();
    matches!(ch.next(), Some('A'..='Z')) && ch.all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

fn is_camel(s: &str) -> bool {
    let mut ch = s.chars();
    matches!(ch.next(), Some('A'..='Z')) && ch.all(|c| c.is_ascii_alphanumeric())
}

fn parse_type(ctx: &Ctx, pkg: &str, s: &str) -> (Base, Arr) {
    let (elem, arr) = match s.find('[') {
        Some(i) => {
            if !s.ends_with(']') {
                ctx.fail(format!("bad array type `{s}`"));
            }
            let inner = &s[i + 1..s.len() - 1];
            let arr = if inner.is_empty() {
                Arr::Seq
            } else if let Some(n) = inner.strip_prefix("<=") {
                n.parse::<usize>().unwrap_or_else(|_| ctx.fail(format!("bad array bound in `{s}`")));
                Arr::Seq
            } else {
                let n = inner.parse::<usize>().unwrap_or_else(|_| ctx.fail(format!("bad array size in `{s}`")));
                if n == 0 || n > MAX_FIXED {
                    ctx.fail(format!("fixed array size {n} unsupported (1..={MAX_FIXED}) in `{s}`"));
                }
                Arr::Fixed(n)
            };
            (&s[..i], arr)
        }
        None => (s, Arr::Scalar),
    };
    let base = if let Some(p) = Prim::parse(elem) {
        Base::Prim(p)
    } else if elem == "string" {
        Base::Str
    } else if let Some(n) = elem.strip_prefix("string<=") {
        n.parse::<usize>().unwrap_or_else(|_| ctx.fail(format!("bad string bound in `{s}`")));
        Base::Str
    } else if elem == "wstring" || elem.starts_with("wstring<=") {
        ctx.fail("wstring is not supported")
    } else {
        let parts: Vec<&str> = elem.split('/').collect();
        let (p, n) = match parts.as_slice() {
            [n] => (pkg, *n),
            [p, n] => (*p, *n),
            [p, "msg", n] => (*p, *n),
            _ => ctx.fail(format!("bad type `{elem}`")),
        };
        if !is_snake(p) || !is_camel(n) {
            ctx.fail(format!("unknown or malformed type `{elem}`"));
        }
        Base::Nested { pkg: p.to_string(), name: n.to_string() }
    };
    (base, arr)
}

fn parse_msg(pkg: &str, name: &str, path: &Path) -> MsgDef {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: cannot read: {e}", path.display()));
    let mut def = MsgDef { pkg: pkg.to_string(), name: name.to_string(), doc: vec![], fields: vec![], consts: vec![] };
    let mut pending_doc: Vec<String> = vec![];
    let mut seen_item = false;
    let mut names = BTreeSet::new();
    for (i, raw) in text.lines().enumerate() {
        let ctx = Ctx { file: path, line: i + 1 };
        let (code, comment) = split_comment(raw);
        let code = code.trim();
        if code.is_empty() {
            if let Some(c) = comment {
                pending_doc.push(c.strip_prefix(' ').unwrap_or(c).trim_end().to_string());
            } else if !seen_item && !pending_doc.is_empty() {
                // A blank line ends the message's leading comment block.
                def.doc.append(&mut pending_doc);
            } else {
                pending_doc.clear();
            }
            continue;
        }
        if !seen_item && def.doc.is_empty() && !pending_doc.is_empty() {
            def.doc.append(&mut pending_doc);
        }
        seen_item = true;
        let mut doc = std::mem::take(&mut pending_doc);
        if let Some(c) = comment {
            doc.push(c.trim().to_string());
        }
        let (ty, rest) = code
            .split_once(char::is_whitespace)
            .unwrap_or_else(|| ctx.fail(format!("expected `TYPE NAME`, got `{code}`")));
        let rest = rest.trim();
        let name_end = rest.find(|c: char| c.is_whitespace() || c == '=').unwrap_or(rest.len());
        let item_name = &rest[..name_end];
        let after = rest[name_end..].trim_start();
        let (base, arr) = parse_type(&ctx, pkg, ty);
        if !names.insert(item_name.to_string()) {
            ctx.fail(format!("duplicate name `{item_name}`"));
        }
        if let Some(value) = after.strip_prefix('=') {
            if arr != Arr::Scalar || matches!(base, Base::Nested { .. }) {
                ctx.fail("constants must be of a primitive type or string");
            }
            if !is_upper(item_name) {
                ctx.fail(format!("constant name `{item_name}` must be UPPER_CASE"));
            }
            let value = value.trim().to_string();
            if value.is_empty() {
                ctx.fail("constant without value");
            }
            // Validate now, so that errors point at the .msg line.
            literal(&ctx, &base, &value, true);
            def.consts.push(Const { base, name: item_name.to_string(), value, doc });
        } else {
            if !is_snake(item_name) {
                ctx.fail(format!("field name `{item_name}` must be lower_snake_case"));
            }
            if matches!(item_name, "self" | "super" | "crate") {
                ctx.fail(format!("field name `{item_name}` cannot be a Rust identifier"));
            }
            let default = if after.is_empty() {
                None
            } else {
                if matches!(base, Base::Nested { .. }) {
                    ctx.fail("default values only for primitive types and strings");
                }
                let fake = Field {
                    base: base.clone(),
                    arr,
                    name: item_name.to_string(),
                    default: Some(after.to_string()),
                    doc: vec![],
                };
                default_expr(&ctx, &fake);
                Some(after.to_string())
            };
            def.fields.push(Field { base, arr, name: item_name.to_string(), default, doc });
        }
    }
    if !seen_item && def.doc.is_empty() {
        def.doc = pending_doc;
    }
    if def.fields.is_empty() {
        def.fields.push(Field {
            base: Base::Prim(Prim::U8),
            arr: Arr::Scalar,
            name: "structure_needs_at_least_one_member".into(),
            default: None,
            doc: vec!["Placeholder member that rosidl adds to messages without fields.".into()],
        });
    }
    def
}

fn unquote(ctx: &Ctx, v: &str) -> String {
    let v = v.trim();
    for q in ['"', '\''] {
        if let Some(inner) = v.strip_prefix(q) {
            let inner = inner.strip_suffix(q).unwrap_or_else(|| ctx.fail(format!("unterminated string `{v}`")));
            let mut out = String::new();
            let mut chars = inner.chars();
            while let Some(c) = chars.next() {
                if c == '\\' {
                    match chars.next() {
                        Some('n') => out.push('\n'),
                        Some('t') => out.push('\t'),
                        Some(c) => out.push(c),
                        None => ctx.fail("bad escape"),
                    }
                } else {
                    out.push(c);
                }
            }
            return out;
        }
    }
    v.to_string()
}

/// A Rust literal of a primitive or string value; `for_const` gives `&'static str` for strings.
fn literal(ctx: &Ctx, base: &Base, v: &str, for_const: bool) -> String {
    match base {
        Base::Str => {
            let s = unquote(ctx, v);
            if for_const {
                format!("{s:?}")
            } else {
                format!("::std::string::String::from({s:?})")
            }
        }
        Base::Prim(Prim::Bool) => match v {
            "true" | "True" | "1" => "true".into(),
            "false" | "False" | "0" => "false".into(),
            _ => ctx.fail(format!("bad bool `{v}`")),
        },
        Base::Prim(p @ (Prim::F32 | Prim::F64)) => {
            let x: f64 = v.parse().unwrap_or_else(|_| ctx.fail(format!("bad float `{v}`")));
            if !x.is_finite() {
                ctx.fail(format!("non-finite float `{v}`"));
            }
            format!("{x:?}_{}", p.rust())
        }
        Base::Prim(p) => {
            let x: i128 = v.parse().unwrap_or_else(|_| ctx.fail(format!("bad integer `{v}`")));
            let (lo, hi) = p.int_range().unwrap();
            if x < lo || x > hi {
                ctx.fail(format!("{v} out of range for {}", p.rust()));
            }
            format!("{x}_{}", p.rust())
        }
        Base::Nested { .. } => ctx.fail("no literal for nested types"),
    }
}

fn is_big(f: &Field) -> bool {
    matches!(f.arr, Arr::Fixed(n) if n > SERDE_ARRAY_MAX)
}

fn default_expr(ctx: &Ctx, f: &Field) -> String {
    let Some(v) = &f.default else {
        if is_big(f) {
            return "::core::array::from_fn(|_| ::core::default::Default::default())".into();
        }
        return "::core::default::Default::default()".into();
    };
    match f.arr {
        Arr::Scalar => literal(ctx, &f.base, v, false),
        Arr::Fixed(_) | Arr::Seq => {
            let inner = v
                .trim()
                .strip_prefix('[')
                .and_then(|x| x.strip_suffix(']'))
                .unwrap_or_else(|| ctx.fail(format!("array default must be `[..]`, got `{v}`")));
            if matches!(f.base, Base::Str) && (inner.contains('"') || inner.contains('\'')) {
                ctx.fail("quoted string array defaults are not supported");
            }
            let items: Vec<String> = inner
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(|s| literal(ctx, &f.base, s, false))
                .collect();
            match f.arr {
                Arr::Fixed(n) if items.len() != n => {
                    ctx.fail(format!("default has {} elements, array has {n}", items.len()))
                }
                Arr::Fixed(_) => format!("[{}]", items.join(", ")),
                _ => format!("vec![{}]", items.join(", ")),
            }
        }
    }
}

fn rust_module(pkg: &str) -> String {
    if pkg == OWN_PACKAGE {
        "crate::msg".into()
    } else {
        format!("crate::{pkg}")
    }
}

fn rust_type(f: &Field) -> String {
    let elem = match &f.base {
        Base::Prim(p) => p.rust().to_string(),
        Base::Str => "::std::string::String".into(),
        Base::Nested { pkg, name } => format!("{}::{name}", rust_module(pkg)),
    };
    match f.arr {
        Arr::Scalar => elem,
        Arr::Fixed(n) => format!("[{elem}; {n}]"),
        Arr::Seq => format!("::std::vec::Vec<{elem}>"),
    }
}

const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "else", "enum", "extern", "false", "fn", "for", "if", "impl", "in", "let",
    "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "static", "struct", "trait", "true", "type",
    "unsafe", "use", "where", "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

fn ident(name: &str) -> String {
    if KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

fn write_doc(out: &mut String, indent: &str, doc: &[String]) {
    for d in doc {
        writeln!(out, "{indent}#[doc = {:?}]", format!(" {d}")).unwrap();
    }
}

/// Which types can derive `Copy` and which `Eq + Hash` (recursively over nested types).
#[derive(Default)]
struct Traits {
    copy: BTreeSet<(String, String)>,
    eq: BTreeSet<(String, String)>,
}

fn compute_traits(defs: &[&MsgDef]) -> Traits {
    let mut t = Traits::default();
    loop {
        let mut changed = false;
        for d in defs {
            let key = (d.pkg.clone(), d.name.clone());
            let copy = d.fields.iter().all(|f| {
                f.arr != Arr::Seq
                    && match &f.base {
                        Base::Prim(_) => true,
                        Base::Str => false,
                        Base::Nested { pkg, name } => t.copy.contains(&(pkg.clone(), name.clone())),
                    }
            });
            let eq = d.fields.iter().all(|f| match &f.base {
                Base::Prim(p) => !matches!(p, Prim::F32 | Prim::F64),
                Base::Str => true,
                Base::Nested { pkg, name } => t.eq.contains(&(pkg.clone(), name.clone())),
            });
            if copy && t.copy.insert(key.clone()) {
                changed = true;
            }
            if eq && t.eq.insert(key) {
                changed = true;
            }
        }
        if !changed {
            return t;
        }
    }
}

fn emit(def: &MsgDef, traits: &Traits, out: &mut String) {
    emit_as(def, traits, out, None)
}

/// `action`: Some((action name, part)) for a part of an `.action` file (no `RosMessage`: it is
/// not a `msg` type).
fn emit_as(def: &MsgDef, traits: &Traits, out: &mut String, action: Option<(&str, &str)>) {
    let mut doc = def.doc.clone();
    if !doc.is_empty() {
        doc.push(String::new());
    }
    match action {
        Some((a, part)) => doc.push(format!("The {part} of ROS 2 action `{OWN_PACKAGE}/action/{a}`.")),
        None => doc.push(format!("ROS 2 message `{}/msg/{}`.", def.pkg, def.name)),
    }
    write_doc(out, "", &doc);
    let has_defaults = def.fields.iter().any(|f| f.default.is_some() || is_big(f));
    let key = (def.pkg.clone(), def.name.clone());
    let mut derives = String::from("Debug, Clone, PartialEq");
    if traits.copy.contains(&key) {
        derives.push_str(", Copy");
    }
    if traits.eq.contains(&key) {
        derives.push_str(", Eq, Hash");
    }
    if !has_defaults {
        derives.push_str(", Default");
    }
    derives.push_str(", ::serde::Serialize, ::serde::Deserialize");
    writeln!(out, "#[derive({derives})]").unwrap();
    writeln!(out, "pub struct {} {{", def.name).unwrap();
    for f in &def.fields {
        write_doc(out, "    ", &f.doc);
        if is_big(f) {
            writeln!(out, "    #[serde(with = \"::serde_big_array::BigArray\")]").unwrap();
        }
        writeln!(out, "    pub {}: {},", ident(&f.name), rust_type(f)).unwrap();
    }
    writeln!(out, "}}\n").unwrap();

    if has_defaults {
        // The context only matters for errors, which parse_msg already reported.
        let dummy = PathBuf::from(format!("{}/{}.msg", def.pkg, def.name));
        let ctx = Ctx { file: &dummy, line: 0 };
        writeln!(out, "impl ::core::default::Default for {} {{", def.name).unwrap();
        writeln!(out, "    fn default() -> Self {{\n        Self {{").unwrap();
        for f in &def.fields {
            writeln!(out, "            {}: {},", ident(&f.name), default_expr(&ctx, f)).unwrap();
        }
        writeln!(out, "        }}\n    }}\n}}\n").unwrap();
    }

    if !def.consts.is_empty() {
        let dummy = PathBuf::from(format!("{}/{}.msg", def.pkg, def.name));
        let ctx = Ctx { file: &dummy, line: 0 };
        writeln!(out, "impl {} {{", def.name).unwrap();
        for c in &def.consts {
            write_doc(out, "    ", &c.doc);
            let ty = match &c.base {
                Base::Str => "&'static str".to_string(),
                Base::Prim(p) => p.rust().to_string(),
                Base::Nested { .. } => unreachable!(),
            };
            writeln!(out, "    pub const {}: {ty} = {};", c.name, literal(&ctx, &c.base, &c.value, true)).unwrap();
        }
        writeln!(out, "}}\n").unwrap();
    }

    if action.is_none() {
        writeln!(
        out,
        "impl crate::RosMessage for {n} {{\n    const PACKAGE: &'static str = {p:?};\n    const NAME: &'static str = {n:?};\n}}\n",
        n = def.name,
        p = def.pkg
    )
    .unwrap();
    }
    writeln!(out, "#[cfg(feature = \"ros2\")]\nimpl ::ros2_client::Message for {} {{}}\n", def.name).unwrap();
}

fn msg_files(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut v: Vec<(String, PathBuf)> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "msg"))
        .map(|p| (p.file_stem().unwrap().to_str().unwrap().to_string(), p))
        .collect();
    v.sort();
    v
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());

    // package -> its message definitions
    let mut packages: BTreeMap<String, Vec<MsgDef>> = BTreeMap::new();
    let mut add_dir = |pkg: &str, dir: &Path| {
        println!("cargo:rerun-if-changed={}", dir.display());
        for (name, path) in msg_files(dir) {
            println!("cargo:rerun-if-changed={}", path.display());
            if !is_camel(&name) {
                panic!("{}: message name must be CamelCase", path.display());
            }
            packages.entry(pkg.to_string()).or_default().push(parse_msg(pkg, &name, &path));
        }
    };
    add_dir(OWN_PACKAGE, &root.join("msg"));
    let std_dir = root.join("std_defs");
    println!("cargo:rerun-if-changed={}", std_dir.display());
    let mut std_pkgs: Vec<PathBuf> =
        fs::read_dir(&std_dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    std_pkgs.sort();
    for p in std_pkgs {
        let pkg = p.file_name().unwrap().to_str().unwrap().to_string();
        add_dir(&pkg, &p);
    }

    // Actions: each part of action/<Name>.action is parsed as a .msg (written to OUT_DIR).
    let mut actions: Vec<(String, Vec<(&'static str, MsgDef)>)> = vec![];
    let action_dir = root.join("action");
    if action_dir.is_dir() {
        println!("cargo:rerun-if-changed={}", action_dir.display());
        let parts_dir = out_dir.join("action_parts");
        fs::create_dir_all(&parts_dir).unwrap();
        let mut files: Vec<PathBuf> = fs::read_dir(&action_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "action"))
            .collect();
        files.sort();
        for path in files {
            println!("cargo:rerun-if-changed={}", path.display());
            let name = path.file_stem().unwrap().to_str().unwrap().to_string();
            if !is_camel(&name) {
                panic!("{}: action name must be CamelCase", path.display());
            }
            let text = fs::read_to_string(&path).unwrap();
            let mut parts: Vec<String> = vec![String::new()];
            for line in text.lines() {
                if line.trim() == "---" {
                    parts.push(String::new());
                } else {
                    let last = parts.last_mut().unwrap();
                    last.push_str(line);
                    last.push('\n');
                }
            }
            if parts.len() != 3 {
                panic!(
                    "{}: an action has 3 parts (goal --- result --- feedback), found {}",
                    path.display(),
                    parts.len()
                );
            }
            let mut defs = vec![];
            for (part, text) in ["Goal", "Result", "Feedback"].into_iter().zip(parts) {
                let p = parts_dir.join(format!("{name}_{part}.msg"));
                fs::write(&p, text).unwrap();
                let mut d = parse_msg(OWN_PACKAGE, &format!("{name}{part}"), &p);
                // its own key for the derive analysis (`ManeuverGoal` is also a msg)
                d.pkg = ACTION_KEY.to_string();
                defs.push((part, d));
            }
            actions.push((name, defs));
        }
    }

    // Parser self-test definitions (only included by `#[cfg(test)] mod parser_test` in lib.rs).
    let mut test_packages: BTreeMap<String, Vec<MsgDef>> = BTreeMap::new();
    let test_dir = root.join("tests/defs/parser_test");
    if test_dir.is_dir() {
        println!("cargo:rerun-if-changed={}", test_dir.display());
        for (name, path) in msg_files(&test_dir) {
            println!("cargo:rerun-if-changed={}", path.display());
            test_packages.entry("parser_test".into()).or_default().push(parse_msg("parser_test", &name, &path));
        }
    }

    // Every nested type must exist.
    let known: BTreeSet<(String, String)> =
        packages.values().chain(test_packages.values()).flatten().map(|d| (d.pkg.clone(), d.name.clone())).collect();
    for d in packages.values().chain(test_packages.values()).flatten() {
        for f in &d.fields {
            if let Base::Nested { pkg, name } = &f.base {
                if !known.contains(&(pkg.clone(), name.clone())) {
                    panic!(
                        "{}/{}: field `{}` uses unknown type {pkg}/{name} (add its .msg to std_defs/{pkg}/)",
                        d.pkg, d.name, f.name
                    );
                }
            }
        }
    }

    for (_, defs) in &actions {
        for (_, d) in defs {
            for f in &d.fields {
                if let Base::Nested { pkg, name } = &f.base {
                    if !known.contains(&(pkg.clone(), name.clone())) {
                        panic!("action {}: field `{}` uses unknown type {pkg}/{name}", d.name, f.name);
                    }
                }
            }
        }
    }

    let all_defs: Vec<&MsgDef> = packages
        .values()
        .chain(test_packages.values())
        .flatten()
        .chain(actions.iter().flat_map(|(_, d)| d.iter().map(|(_, m)| m)))
        .collect();
    let traits = compute_traits(&all_defs);
    let mut all = String::from(
        "/// Every generated message type as (package, name).\npub const ALL_MESSAGE_TYPES: &[(&str, &str)] = &[\n",
    );
    for (pkg, defs) in &packages {
        let mut out = format!("// Generated by msgs/build.rs from the .msg files of package `{pkg}`. Do not edit.\n\n");
        for d in defs {
            emit(d, &traits, &mut out);
            writeln!(all, "    ({:?}, {:?}),", d.pkg, d.name).unwrap();
        }
        fs::write(out_dir.join(format!("{pkg}.rs")), out).unwrap();
    }
    all.push_str("];\n");
    let mut test_out = String::from("// Generated by msgs/build.rs (parser self-test). Do not edit.\n\n");
    for d in test_packages.values().flatten() {
        emit(d, &traits, &mut test_out);
    }
    fs::write(out_dir.join("parser_test.rs"), test_out).unwrap();
    let mut action_out = String::from("// Generated by msgs/build.rs from action/*.action. Do not edit.\n\n");
    for (name, defs) in &actions {
        for (part, d) in defs {
            emit_as(d, &traits, &mut action_out, Some((name, part)));
        }
    }
    fs::write(out_dir.join("formation_msgs_action.rs"), action_out).unwrap();
    fs::write(out_dir.join("all_types.rs"), all).unwrap();
}

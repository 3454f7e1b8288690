//! Derive macros behind `cpmesh_pipeline::{StageOptions, OptionEnum, Metrics, CsvRow}`
//! and the `#[stage(..)]` attribute: a stage's options, numbers, table rows and
//! description each declared once.
//!
//! Use them through `cpmesh-pipeline`, which re-exports them (the generated code
//! names `::cpmesh_pipeline`). A whole stage:
//!
//! ```
//! use cpmesh_pipeline::{CsvRow, Metrics, Stage, StageContext, StageError, StageOptions, stage};
//!
//! /// The options: one field each, its doc the option's doc (see below).
//! #[derive(serde::Deserialize, StageOptions)]
//! #[serde(deny_unknown_fields)]
//! struct Opts {
//!     /// How many lines
//!     #[option(default = 3, min = 0)]
//!     count: u32,
//! }
//!
//! /// The manifest metrics, in field order; the labelled ones are also rows of the
//! /// report's quantity/value table (`cpmesh_fab::ReportTable::quantities`).
//! #[derive(Metrics)]
//! struct LineMetrics {
//!     #[metric(label = "lines")]
//!     lines: u32,
//!     #[metric(label = "mean length (% of the longest)", fmt = "{:.1}", percent)]
//!     mean_length_rel: f64,
//!     /// Not in the table: no label.
//!     longest: usize,
//! }
//!
//! /// One row of a CSV file: the columns (name, doc) and the cells from one definition
//! /// (`cpmesh_fab::CsvTable::columns_of` and `write` put them in a file and its
//! /// `tables.md` entry).
//! #[derive(CsvRow)]
//! struct LineRow {
//!     /// line number (0-based)
//!     id: usize,
//!     /// length of the line in {units}
//!     #[column(name = "length_{units}", fmt = "{:.2}")]
//!     length: f64,
//!     /// the line before it; empty for the first
//!     previous: Option<usize>,
//! }
//!
//! struct Lines;
//!
//! #[stage(
//!     name = "demo.lines",
//!     summary = "Write numbered lines",
//!     options = Opts,
//!     input(mesh, Mesh, "a mesh (unused)", optional),
//!     output(table, Tables, "line numbers"),
//!     files = ["lines.txt"],
//! )]
//! impl Stage for Lines {
//!     fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
//!         let o: Opts = ctx.options()?;
//!         ctx.write_bytes("lines.txt", b"0\n")?;
//!         LineMetrics { lines: o.count, mean_length_rel: 0.5, longest: 2 }.record(ctx);
//!         ctx.output("table", o.count)
//!     }
//! }
//!
//! assert_eq!(Lines.name(), "demo.lines");
//! assert_eq!(Lines.inputs()[0].name, "mesh");
//! assert!(!Lines.inputs()[0].required);
//! assert_eq!(Lines.options()[0].name, "count");
//! assert_eq!(Lines.files(&Default::default()), ["lines.txt"]);
//!
//! let m = LineMetrics { lines: 3, mean_length_rel: 0.25, longest: 9 };
//! let names: Vec<&str> = m.metrics().iter().map(|(n, _)| *n).collect();
//! assert_eq!(names, ["lines", "mean_length_rel", "longest"]);
//! assert_eq!(m.quantities(), [["lines", "3"], ["mean length (% of the longest)", "25.0"]]);
//!
//! assert_eq!(LineRow::columns("mm")[1], ("length_mm".into(), "length of the line in mm".into()));
//! let row = LineRow { id: 1, length: 2.5, previous: None };
//! assert_eq!(row.cells(), ["1", "2.50", ""]);
//! ```
//!
//! ## `StageOptions`
//!
//! A stage's options are one struct: each field is one option, its doc comment's
//! first paragraph is the option's one-line doc, its Rust type gives the option type,
//! and `#[option(...)]` adds the default (as a value), bounds, `input_file` and enum
//! values.
//!
//! Type mapping: `bool` → bool; integers → int (unsigned ones get `min = 0` unless a
//! bound is given); `f32`/`f64` → float; `String` → string; `PathBuf` → path;
//! `Vec<_>` / `[_; N]` of those → float-, int- or string-array; `toml::Table` → table;
//! `Option<T>` → T, optional (absent when not set) unless it has a default; any other
//! type → enum, with the values of its `OptionEnum` derive (or `values = [..]`).
//!
//! Attributes: `default = <literal or array of literals>`, `default_toml = "<TOML
//! text>"` (for values Rust attribute syntax cannot write, e.g. `"{}"`), `min = x`,
//! `max = x`, `input_file` (a path that must exist, hashed into the manifest),
//! `values = ["a", "b"]` (enum values of a type that cannot derive `OptionEnum`),
//! `ty = "table"` (override the inferred type: bool int float length string path table
//! float_array length_array int_array string_array; `ty = "length"` on an `f64` field takes `2.5` in
//! model units or `"3000 mm"`, and the stage reads the value converted to model units;
//! `ty = "length_array"` on a `Vec<f64>` the same for each element). `#[serde(rename = "..")]` renames the option.
//!
//! ## `Metrics`
//!
//! Every field is a metric named after the field (`#[metric(name = "..")]` renames
//! it), stored as serde serializes it; an `Option` that is `None` is left out. A field
//! with `label = ".."` is also a row of the report table, its value shown through
//! `fmt = ".."` (a format string with one hole, `"{}"` by default), multiplied by 100
//! first with `percent`. `#[metric(flatten)]` on a field whose type is itself
//! `Metrics` puts its metrics and rows in that place.
//!
//! ## `CsvRow`
//!
//! Every field is a column named after the field (`#[column(name = "..")]`, where
//! `{units}` stands for the project unit), documented by its doc comment's first
//! paragraph (required; `{units}` works there too). A cell is the field through
//! `fmt = ".."` (`Display` by default, the same text as `to_string()`); an `Option`
//! that is `None` is an empty cell; `with = path` formats it by a function of the
//! value instead (`fn(f64) -> String`, say). `xyz` on a field with `x`, `y`, `z` (a
//! `glam::DVec3`) makes three columns, `{axis}` in the name (default
//! `<field>_{axis}`) and in the doc standing for `x`, `y`, `z`, each cell formatted as
//! above. The cells are formatted here rather than by serde
//! because the files' numbers are written as `Display` (`1`, `0.0000001`) or in a
//! declared format, which the `csv` crate's serde writer (shortest round-trip,
//! `1.0`, `1e-7`) would change; the `csv` crate still writes and quotes the record.
//!
//! ## `#[stage(..)]`
//!
//! On an `impl Stage for X` block, adds the methods the arguments name: `name = ".."`
//! and `summary = ".."` (required unless the block has the method), `options = Type`
//! (its `StageOptions`; none when left out), `input(slot, Kind, "doc")` and
//! `output(slot, Kind, "doc")` once per slot in order, followed by `optional` and (for
//! inputs) `many` where they apply, and `files = ["a.csv", "sheets/"]`. `Kind` is an
//! `ArtifactKind` variant (`CpMesh`) or any expression of that type
//! (`POLY_MESH_KIND`, `ArtifactKind::Custom("quad_mesh")`). A method the block defines
//! itself (`files` that depend on the options, `validate`) is left alone; naming it in
//! the attribute too is an error.

mod report;
mod stage;

use proc_macro::TokenStream;
use proc_macro2::{Span, TokenStream as Tokens};
use quote::quote;
use syn::punctuated::Punctuated;
use syn::spanned::Spanned;
use syn::{
    Attribute, Data, DeriveInput, Error, Expr, ExprLit, Fields, GenericArgument, Lit, Meta,
    PathArguments, Token, Type, UnOp, parse_macro_input,
};

/// Implements `cpmesh_pipeline::StageOptions` (the `OptionSpec` list) for a struct.
#[proc_macro_derive(StageOptions, attributes(option))]
pub fn derive_stage_options(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    stage_options(&input)
        .unwrap_or_else(Error::into_compile_error)
        .into()
}

/// Implements `cpmesh_pipeline::OptionEnum` (the accepted strings) for a unit enum,
/// naming the variants as serde does (`rename_all`, `rename`).
#[proc_macro_derive(OptionEnum)]
pub fn derive_option_enum(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    option_enum(&input)
        .unwrap_or_else(Error::into_compile_error)
        .into()
}

/// Implements `cpmesh_pipeline::Metrics` for a struct: every field a manifest metric
/// (in field order), every field with a `label` a row of the report's quantity/value
/// table.
#[proc_macro_derive(Metrics, attributes(metric))]
pub fn derive_metrics(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    report::metrics(&input)
        .unwrap_or_else(Error::into_compile_error)
        .into()
}

/// Implements `cpmesh_pipeline::CsvRow` for a struct: one field a column, its doc
/// comment the column's documentation.
#[proc_macro_derive(CsvRow, attributes(column))]
pub fn derive_csv_row(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    report::csv_row(&input)
        .unwrap_or_else(Error::into_compile_error)
        .into()
}

/// On an `impl Stage for X` block: adds `name`, `summary`, `options`, `inputs`,
/// `outputs` and `files` from the attribute's arguments.
#[proc_macro_attribute]
pub fn stage(attr: TokenStream, item: TokenStream) -> TokenStream {
    let item = parse_macro_input!(item as syn::ItemImpl);
    stage::stage(attr.into(), item)
        .unwrap_or_else(Error::into_compile_error)
        .into()
}

/// The option type as the derive infers it from a Rust type.
enum Kind {
    Bool,
    Int {
        unsigned: bool,
    },
    Float,
    /// A length with an optional unit, handed to the stage as `f64` in model units.
    Length,
    String,
    Path,
    Table,
    FloatArray,
    /// Lengths, each handed to the stage in model units (`Vec<f64>`).
    LengthArray,
    IntArray {
        unsigned: bool,
    },
    StringArray,
    /// Not a known scalar: an enum whose values come from `OptionEnum`.
    Enum(Box<Type>),
}

fn last_ident(ty: &Type) -> Option<(String, &PathArguments)> {
    match ty {
        Type::Path(p) => p
            .path
            .segments
            .last()
            .map(|s| (s.ident.to_string(), &s.arguments)),
        _ => None,
    }
}

fn single_generic(args: &PathArguments) -> Option<&Type> {
    match args {
        PathArguments::AngleBracketed(a) if a.args.len() == 1 => match &a.args[0] {
            GenericArgument::Type(t) => Some(t),
            _ => None,
        },
        _ => None,
    }
}

fn scalar_kind(ty: &Type) -> Kind {
    match last_ident(ty) {
        Some((name, _)) => match name.as_str() {
            "bool" => Kind::Bool,
            "u8" | "u16" | "u32" | "u64" | "u128" | "usize" => Kind::Int { unsigned: true },
            "i8" | "i16" | "i32" | "i64" | "i128" | "isize" => Kind::Int { unsigned: false },
            "f32" | "f64" => Kind::Float,
            "String" => Kind::String,
            "PathBuf" => Kind::Path,
            "Table" => Kind::Table,
            _ => Kind::Enum(Box::new(ty.clone())),
        },
        None => Kind::Enum(Box::new(ty.clone())),
    }
}

fn array_of(elem: &Type, at: Span) -> syn::Result<Kind> {
    match scalar_kind(elem) {
        Kind::Float => Ok(Kind::FloatArray),
        Kind::Int { unsigned } => Ok(Kind::IntArray { unsigned }),
        Kind::String => Ok(Kind::StringArray),
        _ => Err(Error::new(
            at,
            "an array option holds numbers or strings; use `#[option(ty = \"table\")]` and parse it yourself for anything else",
        )),
    }
}

/// The kind of a field type, and whether it was wrapped in `Option`.
fn infer_kind(ty: &Type) -> syn::Result<(Kind, bool)> {
    if let Type::Array(a) = ty {
        return Ok((array_of(&a.elem, ty.span())?, false));
    }
    if let Some((name, args)) = last_ident(ty) {
        if name == "Option"
            && let Some(inner) = single_generic(args)
        {
            return Ok((infer_kind(inner)?.0, true));
        }
        if name == "Vec"
            && let Some(inner) = single_generic(args)
        {
            return Ok((array_of(inner, ty.span())?, false));
        }
    }
    Ok((scalar_kind(ty), false))
}

fn kind_from_name(name: &str, at: Span) -> syn::Result<Kind> {
    Ok(match name {
        "bool" => Kind::Bool,
        "int" => Kind::Int { unsigned: false },
        "float" => Kind::Float,
        "length" => Kind::Length,
        "string" => Kind::String,
        "path" => Kind::Path,
        "table" => Kind::Table,
        "float_array" => Kind::FloatArray,
        "length_array" => Kind::LengthArray,
        "int_array" => Kind::IntArray { unsigned: false },
        "string_array" => Kind::StringArray,
        _ => {
            return Err(Error::new(
                at,
                "`ty` is one of bool int float length string path table float_array length_array int_array string_array",
            ));
        }
    })
}

/// What `#[option(...)]` says about one field.
#[derive(Default)]
struct OptionAttr {
    default: Option<String>,
    min: Option<f64>,
    max: Option<f64>,
    input_file: bool,
    values: Option<Vec<String>>,
    ty: Option<(String, Span)>,
}

fn number(e: &Expr) -> syn::Result<f64> {
    let text = toml_literal(e)?;
    text.replace('_', "")
        .parse::<f64>()
        .map_err(|_| Error::new(e.span(), "expected a number"))
}

/// Rust literal syntax → the same value as TOML text.
fn toml_literal(e: &Expr) -> syn::Result<String> {
    match e {
        Expr::Lit(ExprLit { lit, .. }) => match lit {
            Lit::Str(s) => Ok(toml_string(&s.value())),
            Lit::Int(i) => Ok(i.base10_digits().to_string()),
            Lit::Float(f) => {
                let t = f.base10_digits();
                // `1.` is Rust but not TOML.
                Ok(if t.ends_with('.') {
                    format!("{t}0")
                } else {
                    t.to_string()
                })
            }
            Lit::Bool(b) => Ok(b.value.to_string()),
            _ => Err(Error::new(
                lit.span(),
                "a default is a string, number or bool literal",
            )),
        },
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => {
            Ok(format!("-{}", toml_literal(&u.expr)?))
        }
        Expr::Array(a) => {
            let items: syn::Result<Vec<String>> = a.elems.iter().map(toml_literal).collect();
            Ok(format!("[{}]", items?.join(", ")))
        }
        Expr::Group(g) => toml_literal(&g.expr),
        _ => Err(Error::new(
            e.span(),
            "a default is a literal or an array of literals; write other TOML as `default_toml = \"...\"`",
        )),
    }
}

fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn string_value(e: &Expr) -> syn::Result<String> {
    match e {
        Expr::Lit(ExprLit {
            lit: Lit::Str(s), ..
        }) => Ok(s.value()),
        _ => Err(Error::new(e.span(), "expected a string literal")),
    }
}

fn parse_option_attr(attrs: &[Attribute]) -> syn::Result<OptionAttr> {
    let mut out = OptionAttr::default();
    for attr in attrs.iter().filter(|a| a.path().is_ident("option")) {
        attr.parse_nested_meta(|meta| {
            let key = meta
                .path
                .get_ident()
                .map(|i| i.to_string())
                .unwrap_or_default();
            match key.as_str() {
                "input_file" => out.input_file = true,
                "default" => out.default = Some(toml_literal(&meta.value()?.parse()?)?),
                "default_toml" => out.default = Some(string_value(&meta.value()?.parse()?)?),
                "min" => out.min = Some(number(&meta.value()?.parse()?)?),
                "max" => out.max = Some(number(&meta.value()?.parse()?)?),
                "ty" => {
                    let e: Expr = meta.value()?.parse()?;
                    out.ty = Some((string_value(&e)?, e.span()));
                }
                "values" => {
                    let e: Expr = meta.value()?.parse()?;
                    let Expr::Array(a) = &e else {
                        return Err(Error::new(e.span(), "expected [\"a\", \"b\", ...]"));
                    };
                    out.values = Some(a.elems.iter().map(string_value).collect::<Result<_, _>>()?);
                }
                _ => {
                    return Err(meta.error(
                        "unknown option attribute; expected default, default_toml, min, max, input_file, values or ty",
                    ));
                }
            }
            Ok(())
        })?;
    }
    Ok(out)
}

/// `key = "value"` entries of `#[serde(...)]` attributes.
fn serde_name_value(attrs: &[Attribute], key: &str) -> syn::Result<Option<String>> {
    for attr in attrs.iter().filter(|a| a.path().is_ident("serde")) {
        let metas = attr.parse_args_with(Punctuated::<Meta, Token![,]>::parse_terminated)?;
        for m in metas {
            if let Meta::NameValue(nv) = m
                && nv.path.is_ident(key)
            {
                return string_value(&nv.value).map(Some);
            }
        }
    }
    Ok(None)
}

/// The first paragraph of the doc comment, on one line.
fn doc_line(attrs: &[Attribute]) -> String {
    let mut lines = Vec::new();
    for attr in attrs {
        if let Meta::NameValue(nv) = &attr.meta
            && nv.path.is_ident("doc")
            && let Ok(s) = string_value(&nv.value)
        {
            lines.push(s);
        }
    }
    let mut words = Vec::new();
    for l in &lines {
        let l = l.trim();
        if l.is_empty() {
            if words.is_empty() {
                continue;
            }
            break;
        }
        words.push(l.to_string());
    }
    words.join(" ")
}

fn option_type(kind: &Kind, values: &Option<Vec<String>>) -> Tokens {
    let p = quote!(::cpmesh_pipeline::OptionType);
    if let Some(v) = values {
        return quote!(#p::Enum(&[#(#v),*]));
    }
    match kind {
        Kind::Bool => quote!(#p::Bool),
        Kind::Int { .. } => quote!(#p::Int),
        Kind::Float => quote!(#p::Float),
        Kind::Length => quote!(#p::Length),
        Kind::String => quote!(#p::String),
        Kind::Path => quote!(#p::Path),
        Kind::Table => quote!(#p::Table),
        Kind::FloatArray => quote!(#p::FloatArray),
        Kind::LengthArray => quote!(#p::LengthArray),
        Kind::IntArray { .. } => quote!(#p::IntArray),
        Kind::StringArray => quote!(#p::StringArray),
        Kind::Enum(ty) => quote!(#p::Enum(<#ty as ::cpmesh_pipeline::OptionEnum>::VALUES)),
    }
}

fn stage_options(input: &DeriveInput) -> syn::Result<Tokens> {
    let Data::Struct(data) = &input.data else {
        return Err(Error::new(
            input.ident.span(),
            "StageOptions is derived for a struct with named fields",
        ));
    };
    let Fields::Named(fields) = &data.fields else {
        return Err(Error::new(
            input.ident.span(),
            "StageOptions is derived for a struct with named fields",
        ));
    };
    let mut specs = Vec::new();
    for f in &fields.named {
        let ident = f.ident.as_ref().expect("named field");
        let name = match serde_name_value(&f.attrs, "rename")? {
            Some(n) => n,
            None => ident.to_string().trim_start_matches("r#").to_string(),
        };
        let doc = doc_line(&f.attrs);
        if doc.is_empty() {
            return Err(Error::new(
                ident.span(),
                format!(
                    "option `{name}` needs a doc comment (its first paragraph is the option's documentation)"
                ),
            ));
        }
        let attr = parse_option_attr(&f.attrs)?;
        let (kind, is_option) = match &attr.ty {
            Some((t, at)) => (
                kind_from_name(t, *at)?,
                last_ident(&f.ty).is_some_and(|(n, _)| n == "Option"),
            ),
            None => infer_kind(&f.ty)?,
        };
        if attr.input_file && !matches!(kind, Kind::Path) {
            return Err(Error::new(
                ident.span(),
                "`input_file` is for path options (`PathBuf`)",
            ));
        }
        let ty = option_type(&kind, &attr.values);
        let mut spec = quote!(::cpmesh_pipeline::OptionSpec::new(#name, #ty, #doc));
        match (&attr.default, is_option) {
            (Some(d), _) => spec = quote!(#spec.default(#d)),
            (None, true) => spec = quote!(#spec.optional()),
            (None, false) => {}
        }
        let unsigned = matches!(
            kind,
            Kind::Int { unsigned: true } | Kind::IntArray { unsigned: true }
        );
        let min = attr.min.or((unsigned && attr.max.is_none()).then_some(0.0));
        if let Some(m) = min {
            spec = quote!(#spec.min(#m));
        }
        if let Some(m) = attr.max {
            spec = quote!(#spec.max(#m));
        }
        if attr.input_file {
            spec = quote!(#spec.must_exist());
        }
        specs.push(spec);
    }
    let ident = &input.ident;
    let (impl_g, ty_g, where_g) = input.generics.split_for_impl();
    Ok(quote! {
        impl #impl_g ::cpmesh_pipeline::StageOptions for #ident #ty_g #where_g {
            const SPECS: &'static [::cpmesh_pipeline::OptionSpec] = &[#(#specs),*];
        }
    })
}

fn rename_variant(ident: &str, rule: Option<&str>, at: Span) -> syn::Result<String> {
    let snake = || {
        let mut s = String::new();
        for (i, c) in ident.chars().enumerate() {
            if c.is_uppercase() {
                if i > 0 {
                    s.push('_');
                }
                s.extend(c.to_lowercase());
            } else {
                s.push(c);
            }
        }
        s
    };
    Ok(match rule {
        None => ident.to_string(),
        Some("lowercase") => ident.to_lowercase(),
        Some("UPPERCASE") => ident.to_uppercase(),
        Some("snake_case") => snake(),
        Some("kebab-case") => snake().replace('_', "-"),
        Some("SCREAMING_SNAKE_CASE") => snake().to_uppercase(),
        Some(other) => {
            return Err(Error::new(
                at,
                format!(
                    "OptionEnum does not know serde's rename_all = \"{other}\"; rename the variants one by one"
                ),
            ));
        }
    })
}

fn option_enum(input: &DeriveInput) -> syn::Result<Tokens> {
    let Data::Enum(data) = &input.data else {
        return Err(Error::new(
            input.ident.span(),
            "OptionEnum is derived for an enum of unit variants",
        ));
    };
    let rule = serde_name_value(&input.attrs, "rename_all")?;
    let mut values = Vec::new();
    for v in &data.variants {
        if !matches!(v.fields, Fields::Unit) {
            return Err(Error::new(
                v.ident.span(),
                "OptionEnum variants carry no data (the option is a plain string)",
            ));
        }
        let name = match serde_name_value(&v.attrs, "rename")? {
            Some(n) => n,
            None => rename_variant(&v.ident.to_string(), rule.as_deref(), v.ident.span())?,
        };
        values.push(name);
    }
    let ident = &input.ident;
    let (impl_g, ty_g, where_g) = input.generics.split_for_impl();
    Ok(quote! {
        impl #impl_g ::cpmesh_pipeline::OptionEnum for #ident #ty_g #where_g {
            const VALUES: &'static [&'static str] = &[#(#values),*];
        }
    })
}

//! `#[stage(...)]` on an `impl Stage for X` block: the stage's static description
//! (name, summary, options, slots, files) written once, as data, above its `run`.

use proc_macro2::{Span, TokenStream as Tokens};
use quote::quote;
use syn::parse::ParseStream;
use syn::spanned::Spanned;
use syn::{Error, Expr, Ident, ImplItem, ItemImpl, LitStr, Token, Type};

use crate::string_value;

struct Slot {
    name: LitStr,
    kind: Tokens,
    doc: LitStr,
    optional: bool,
    many: bool,
}

#[derive(Default)]
struct StageAttr {
    name: Option<LitStr>,
    summary: Option<LitStr>,
    options: Option<Type>,
    inputs: Option<Vec<Slot>>,
    outputs: Option<Vec<Slot>>,
    files: Option<Vec<LitStr>>,
}

/// `CpMesh` → `ArtifactKind::CpMesh`; anything else (`POLY_MESH_KIND`,
/// `ArtifactKind::Custom("quad_mesh")`) is an expression of type `ArtifactKind`.
fn artifact_kind(e: &Expr) -> Tokens {
    if let Expr::Path(p) = e
        && p.qself.is_none()
        && let Some(ident) = p.path.get_ident()
    {
        let s = ident.to_string();
        let camel = s.starts_with(|c: char| c.is_ascii_uppercase())
            && s.chars().any(|c| c.is_ascii_lowercase());
        if camel {
            return quote!(::cpmesh_pipeline::ArtifactKind::#ident);
        }
    }
    quote!(#e)
}

/// `(name, Kind, "doc")` or `(name, Kind, "doc", optional)` / `..., many)`.
fn parse_slot(input: ParseStream, output: bool) -> syn::Result<Slot> {
    let content;
    syn::parenthesized!(content in input);
    let name: Ident = content.parse()?;
    content.parse::<Token![,]>()?;
    let kind: Expr = content.parse()?;
    content.parse::<Token![,]>()?;
    let doc: LitStr = content.parse()?;
    let mut slot = Slot {
        name: LitStr::new(&name.to_string(), name.span()),
        kind: artifact_kind(&kind),
        doc,
        optional: false,
        many: false,
    };
    while content.parse::<Option<Token![,]>>()?.is_some() {
        if content.is_empty() {
            break;
        }
        let flag: Ident = content.parse()?;
        match flag.to_string().as_str() {
            "optional" => slot.optional = true,
            "many" if !output => slot.many = true,
            _ => {
                return Err(Error::new(
                    flag.span(),
                    if output {
                        "an output slot takes `optional` after its doc"
                    } else {
                        "an input slot takes `optional` and/or `many` after its doc"
                    },
                ));
            }
        }
    }
    Ok(slot)
}

fn parse_stage_attr(attr: Tokens) -> syn::Result<StageAttr> {
    let mut out = StageAttr::default();
    let parser = syn::meta::parser(|meta| {
        let key = meta
            .path
            .get_ident()
            .map(|i| i.to_string())
            .unwrap_or_default();
        let lit = |e: &Expr| string_value(e).map(|s| LitStr::new(&s, e.span()));
        match key.as_str() {
            "name" => out.name = Some(lit(&meta.value()?.parse()?)?),
            "summary" => out.summary = Some(lit(&meta.value()?.parse()?)?),
            "options" => out.options = Some(meta.value()?.parse()?),
            "input" => out
                .inputs
                .get_or_insert_with(Vec::new)
                .push(parse_slot(meta.input, false)?),
            "output" => out
                .outputs
                .get_or_insert_with(Vec::new)
                .push(parse_slot(meta.input, true)?),
            "files" => {
                let e: Expr = meta.value()?.parse()?;
                let Expr::Array(a) = &e else {
                    return Err(Error::new(
                        e.span(),
                        "expected files = [\"a.csv\", \"sheets/\"]",
                    ));
                };
                out.files = Some(a.elems.iter().map(lit).collect::<Result<_, _>>()?);
            }
            _ => {
                return Err(meta.error(
                    "unknown stage attribute; expected name, summary, options, input(..), output(..) or files",
                ));
            }
        }
        Ok(())
    });
    syn::parse::Parser::parse2(parser, attr)?;
    Ok(out)
}

fn slot_tokens(slots: &[Slot]) -> Tokens {
    let specs = slots.iter().map(|s| {
        let (name, kind, doc) = (&s.name, &s.kind, &s.doc);
        let ctor = if s.optional {
            quote!(optional)
        } else {
            quote!(required)
        };
        let mut spec = quote!(::cpmesh_pipeline::SlotSpec::#ctor(#name, #kind, #doc));
        if s.many {
            spec = quote!(#spec.many());
        }
        spec
    });
    quote! {
        const SLOTS: &[::cpmesh_pipeline::SlotSpec] = &[#(#specs),*];
        SLOTS
    }
}

pub(crate) fn stage(attr: Tokens, item: ItemImpl) -> syn::Result<Tokens> {
    let a = parse_stage_attr(attr)?;
    let mut item = item;
    let defined: Vec<String> = item
        .items
        .iter()
        .filter_map(|i| match i {
            ImplItem::Fn(f) => Some(f.sig.ident.to_string()),
            _ => None,
        })
        .collect();
    let has = |n: &str| defined.iter().any(|d| d == n);
    let mut added: Vec<Tokens> = Vec::new();
    let mut add = |method: &str, given: bool, body: Option<Tokens>| -> syn::Result<()> {
        match (given, has(method)) {
            (true, true) => Err(Error::new(
                Span::call_site(),
                format!("`{method}` is given in #[stage(..)] and as `fn {method}`; keep one"),
            )),
            (_, true) => Ok(()),
            (_, false) => {
                if let Some(b) = body {
                    added.push(b);
                }
                Ok(())
            }
        }
    };
    let required = |v: &Option<LitStr>, key: &str| -> syn::Result<Option<Tokens>> {
        match v {
            Some(s) => Ok(Some(quote!(#s))),
            None if has(key) => Ok(None),
            None => Err(Error::new(
                Span::call_site(),
                format!("#[stage(..)] needs `{key} = \"...\"` (or the impl its `fn {key}`)"),
            )),
        }
    };
    if let Some(v) = required(&a.name, "name")? {
        add(
            "name",
            true,
            Some(quote!(fn name(&self) -> &'static str { #v })),
        )?;
    }
    if let Some(v) = required(&a.summary, "summary")? {
        add(
            "summary",
            true,
            Some(quote!(fn summary(&self) -> &'static str { #v })),
        )?;
    }
    let options = match &a.options {
        Some(ty) => quote!(<#ty as ::cpmesh_pipeline::StageOptions>::SPECS),
        None => quote!(&[]),
    };
    add(
        "options",
        a.options.is_some(),
        Some(quote!(fn options(&self) -> &'static [::cpmesh_pipeline::OptionSpec] { #options })),
    )?;
    let inputs = slot_tokens(a.inputs.as_deref().unwrap_or(&[]));
    add(
        "inputs",
        a.inputs.is_some(),
        Some(quote!(fn inputs(&self) -> &'static [::cpmesh_pipeline::SlotSpec] { #inputs })),
    )?;
    let outputs = slot_tokens(a.outputs.as_deref().unwrap_or(&[]));
    add(
        "outputs",
        a.outputs.is_some(),
        Some(quote!(fn outputs(&self) -> &'static [::cpmesh_pipeline::SlotSpec] { #outputs })),
    )?;
    let files_given = a.files.is_some();
    let files = a.files.unwrap_or_default();
    add(
        "files",
        files_given,
        files_given.then(|| {
            quote! {
                fn files(&self, _options: &::cpmesh_pipeline::toml::Table) -> ::std::vec::Vec<&'static str> {
                    ::std::vec![#(#files),*]
                }
            }
        }),
    )?;
    for tokens in added {
        item.items.push(syn::parse2(tokens)?);
    }
    Ok(quote!(#item))
}

//! `#[derive(Metrics)]` and `#[derive(CsvRow)]`: a stage's numbers and a table's
//! rows, each declared once as a struct.

use proc_macro2::TokenStream as Tokens;
use quote::quote;
use syn::spanned::Spanned;
use syn::{Data, DeriveInput, Error, Expr, Fields, FieldsNamed, LitStr};

use crate::{doc_line, last_ident, string_value};

fn named_fields<'a>(input: &'a DeriveInput, what: &str) -> syn::Result<&'a FieldsNamed> {
    match &input.data {
        Data::Struct(s) => match &s.fields {
            Fields::Named(f) => Ok(f),
            _ => Err(Error::new(
                input.ident.span(),
                format!("{what} is derived for a struct with named fields"),
            )),
        },
        _ => Err(Error::new(
            input.ident.span(),
            format!("{what} is derived for a struct with named fields"),
        )),
    }
}

fn is_option(ty: &syn::Type) -> bool {
    last_ident(ty).is_some_and(|(n, _)| n == "Option")
}

/// A `fmt = "{:.3e}"` value: a format string with exactly one `{}`-style hole.
fn format_string(e: &Expr) -> syn::Result<LitStr> {
    let s = string_value(e)?;
    let holes = s.matches('{').count() - 2 * s.matches("{{").count();
    if holes != 1 {
        return Err(Error::new(
            e.span(),
            "`fmt` is a format string with one `{...}` for the value, e.g. \"{:.3e}\"",
        ));
    }
    Ok(LitStr::new(&s, e.span()))
}

/// What `#[metric(...)]` says about one field.
struct MetricAttr {
    name: Option<String>,
    label: Option<String>,
    fmt: Option<LitStr>,
    percent: bool,
    flatten: bool,
}

fn parse_metric_attr(attrs: &[syn::Attribute]) -> syn::Result<MetricAttr> {
    let mut out = MetricAttr {
        name: None,
        label: None,
        fmt: None,
        percent: false,
        flatten: false,
    };
    for attr in attrs.iter().filter(|a| a.path().is_ident("metric")) {
        attr.parse_nested_meta(|meta| {
            let key = meta
                .path
                .get_ident()
                .map(|i| i.to_string())
                .unwrap_or_default();
            match key.as_str() {
                "name" => out.name = Some(string_value(&meta.value()?.parse()?)?),
                "label" => out.label = Some(string_value(&meta.value()?.parse()?)?),
                "fmt" => out.fmt = Some(format_string(&meta.value()?.parse()?)?),
                "percent" => out.percent = true,
                "flatten" => out.flatten = true,
                _ => {
                    return Err(meta.error(
                        "unknown metric attribute; expected name, label, fmt, percent or flatten",
                    ));
                }
            }
            Ok(())
        })?;
    }
    let at = attrs
        .iter()
        .find(|a| a.path().is_ident("metric"))
        .map_or_else(proc_macro2::Span::call_site, |a| a.span());
    if out.flatten
        && (out.label.is_some() || out.name.is_some() || out.fmt.is_some() || out.percent)
    {
        return Err(Error::new(
            at,
            "a `flatten` field takes its names and rows from its own `Metrics`; it has no name, label, fmt or percent",
        ));
    }
    if out.label.is_none() && (out.fmt.is_some() || out.percent) {
        return Err(Error::new(
            at,
            "`fmt` and `percent` say how the report table shows the value; give the row a `label` too",
        ));
    }
    Ok(out)
}

pub(crate) fn metrics(input: &DeriveInput) -> syn::Result<Tokens> {
    let fields = named_fields(input, "Metrics")?;
    let mut records = Vec::new();
    let mut rows = Vec::new();
    for f in &fields.named {
        let ident = f.ident.as_ref().expect("named field");
        let attr = parse_metric_attr(&f.attrs)?;
        if attr.flatten {
            records.push(quote!(out.extend(::cpmesh_pipeline::Metrics::metrics(&self.#ident));));
            rows.push(quote!(out.extend(::cpmesh_pipeline::Metrics::quantities(&self.#ident));));
            continue;
        }
        let name = attr
            .name
            .unwrap_or_else(|| ident.to_string().trim_start_matches("r#").to_string());
        let optional = is_option(&f.ty);
        records.push(if optional {
            quote! {
                if let ::core::option::Option::Some(v) = &self.#ident {
                    out.push((#name, ::cpmesh_pipeline::metric_value(v)));
                }
            }
        } else {
            quote!(out.push((#name, ::cpmesh_pipeline::metric_value(&self.#ident)));)
        });
        let Some(label) = attr.label else { continue };
        let fmt = attr.fmt.unwrap_or_else(|| LitStr::new("{}", ident.span()));
        let shown = |v: Tokens| {
            if attr.percent {
                quote!(::std::format!(#fmt, 100.0 * *#v))
            } else {
                quote!(::std::format!(#fmt, #v))
            }
        };
        rows.push(if optional {
            let cell = shown(quote!(v));
            quote! {
                if let ::core::option::Option::Some(v) = &self.#ident {
                    out.push(::std::vec![::std::string::String::from(#label), #cell]);
                }
            }
        } else {
            let cell = shown(quote!((&self.#ident)));
            quote!(out.push(::std::vec![::std::string::String::from(#label), #cell]);)
        });
    }
    let ident = &input.ident;
    let (impl_g, ty_g, where_g) = input.generics.split_for_impl();
    Ok(quote! {
        impl #impl_g ::cpmesh_pipeline::Metrics for #ident #ty_g #where_g {
            fn metrics(&self) -> ::std::vec::Vec<(&'static str, ::cpmesh_pipeline::MetricValue)> {
                let mut out = ::std::vec::Vec::new();
                #(#records)*
                out
            }
            fn quantities(&self) -> ::std::vec::Vec<::std::vec::Vec<::std::string::String>> {
                let mut out = ::std::vec::Vec::new();
                #(#rows)*
                out
            }
        }
    })
}

/// What `#[column(...)]` says about one field.
struct ColumnAttr {
    name: Option<String>,
    fmt: Option<LitStr>,
    with: Option<syn::Path>,
    xyz: bool,
}

fn parse_column_attr(attrs: &[syn::Attribute]) -> syn::Result<ColumnAttr> {
    let mut out = ColumnAttr {
        name: None,
        fmt: None,
        with: None,
        xyz: false,
    };
    for attr in attrs.iter().filter(|a| a.path().is_ident("column")) {
        attr.parse_nested_meta(|meta| {
            let key = meta
                .path
                .get_ident()
                .map(|i| i.to_string())
                .unwrap_or_default();
            match key.as_str() {
                "name" => out.name = Some(string_value(&meta.value()?.parse()?)?),
                "fmt" => out.fmt = Some(format_string(&meta.value()?.parse()?)?),
                "with" => out.with = Some(meta.value()?.parse()?),
                "xyz" => out.xyz = true,
                _ => {
                    return Err(
                        meta.error("unknown column attribute; expected name, fmt, with or xyz")
                    );
                }
            }
            Ok(())
        })?;
        if out.fmt.is_some() && out.with.is_some() {
            return Err(Error::new(
                attr.span(),
                "a cell is formatted by `fmt` or by the function `with`, not both",
            ));
        }
    }
    Ok(out)
}

pub(crate) fn csv_row(input: &DeriveInput) -> syn::Result<Tokens> {
    let fields = named_fields(input, "CsvRow")?;
    let mut columns = Vec::new();
    let mut cells = Vec::new();
    for f in &fields.named {
        let ident = f.ident.as_ref().expect("named field");
        let attr = parse_column_attr(&f.attrs)?;
        let field = ident.to_string().trim_start_matches("r#").to_string();
        let name = attr.name.clone().unwrap_or_else(|| {
            if attr.xyz {
                format!("{field}_{{axis}}")
            } else {
                field.clone()
            }
        });
        let doc = doc_line(&f.attrs);
        if doc.is_empty() {
            return Err(Error::new(
                ident.span(),
                format!(
                    "column `{name}` needs a doc comment (its first paragraph is the column's entry in tables.md)"
                ),
            ));
        }
        if attr.xyz && !name.contains("{axis}") {
            return Err(Error::new(
                ident.span(),
                "an `xyz` column's name says where the axis goes: `{axis}`, e.g. name = \"{axis}_{units}\"",
            ));
        }
        // The value a cell shows, from `v` (a reference to the field or to the
        // field's value inside `Some`).
        let show = |v: Tokens| match (&attr.with, &attr.fmt) {
            (Some(with), _) => quote!(#with(::core::clone::Clone::clone(#v))),
            (None, Some(fmt)) => quote!(::std::format!(#fmt, #v)),
            (None, None) => quote!(::std::string::ToString::to_string(#v)),
        };
        let axes: Vec<Option<&str>> = if attr.xyz {
            vec![Some("x"), Some("y"), Some("z")]
        } else {
            vec![None]
        };
        for axis in axes {
            let (name, doc) = match axis {
                Some(a) => (name.replace("{axis}", a), doc.replace("{axis}", a)),
                None => (name.clone(), doc.clone()),
            };
            columns.push(quote! {
                (#name.replace("{units}", units), #doc.replace("{units}", units))
            });
            let part = |v: Tokens| match axis {
                Some(a) => {
                    let a = syn::Ident::new(a, ident.span());
                    show(quote!(&#v.#a))
                }
                None => show(v),
            };
            cells.push(if is_option(&f.ty) {
                let cell = part(quote!(v));
                quote! {
                    match &self.#ident {
                        ::core::option::Option::Some(v) => #cell,
                        ::core::option::Option::None => ::std::string::String::new(),
                    }
                }
            } else {
                part(quote!((&self.#ident)))
            });
        }
    }
    let ident = &input.ident;
    let (impl_g, ty_g, where_g) = input.generics.split_for_impl();
    Ok(quote! {
        impl #impl_g ::cpmesh_pipeline::CsvRow for #ident #ty_g #where_g {
            fn columns(units: &str) -> ::std::vec::Vec<(::std::string::String, ::std::string::String)> {
                ::std::vec![#(#columns),*]
            }
            fn cells(&self) -> ::std::vec::Vec<::std::string::String> {
                ::std::vec![#(#cells),*]
            }
        }
    })
}

//! The `#[param(...)]` attribute of one field: its unit, range, default and doc,
//! and the pieces of code generated from them.

use proc_macro2::TokenStream;
use quote::quote;
use syn::{Attribute, Expr, ExprLit, ExprUnary, Field, Ident, Lit, LitStr, Type, UnOp};

/// A declared range: a check the macro writes, or text for a hand-written check.
pub enum Range {
    Positive,
    NonNegative,
    Finite,
    Between(f64, f64),
    EachPositive,
    /// Checked by hand in `build_element`; only the text is declared.
    Text(String),
}

impl Range {
    fn text(&self) -> String {
        match self {
            Range::Positive => "> 0".into(),
            Range::NonNegative => ">= 0".into(),
            Range::Finite => "finite".into(),
            Range::Between(lo, hi) => format!("{lo} to {hi}"),
            Range::EachPositive => "each > 0".into(),
            Range::Text(t) => t.clone(),
        }
    }
}

/// How a field gets its value when the `.ron` file leaves it out.
pub enum Default_ {
    /// No default: the field must be written.
    Required,
    /// `default = EXPR`.
    Value(Expr),
    /// `default` alone, or an `Option` field: `Default::default()`.
    Type,
}

/// One field of a node kind, parsed from its `#[param(...)]` and `///` doc.
pub struct Param {
    pub ident: Ident,
    pub ty: Type,
    pub unit: String,
    pub range: Range,
    pub default: Default_,
    pub default_text: String,
    pub doc: String,
    /// `varies`: the field may follow a time contour (`controls:`); the
    /// element's `set_param` applies it.
    pub varies: bool,
    /// `typical = between(LO, HI)`: the physiological range; a value outside
    /// it loads with a warning (the kind's doc cites where the range comes from).
    pub typical: Option<(f64, f64)>,
    /// The other attributes of the field, kept as written.
    pub attrs: Vec<Attribute>,
    pub vis: syn::Visibility,
}

/// `Some(inner)` when `ty` is `Option<inner>`.
fn option_inner(ty: &Type) -> Option<&Type> {
    let Type::Path(p) = ty else { return None };
    let seg = p.path.segments.last()?;
    if seg.ident != "Option" {
        return None;
    }
    let syn::PathArguments::AngleBracketed(args) = &seg.arguments else { return None };
    match args.args.first()? {
        syn::GenericArgument::Type(t) => Some(t),
        _ => None,
    }
}

/// The value of a (possibly negated) number literal.
fn number(e: &Expr) -> Option<f64> {
    match e {
        Expr::Lit(ExprLit { lit: Lit::Float(f), .. }) => f.base10_parse().ok(),
        Expr::Lit(ExprLit { lit: Lit::Int(i), .. }) => i.base10_parse::<i64>().ok().map(|v| v as f64),
        Expr::Unary(ExprUnary { op: UnOp::Neg(_), expr, .. }) => number(expr).map(|v| -v),
        Expr::Paren(p) => number(&p.expr),
        _ => None,
    }
}

fn parse_range(e: &Expr) -> syn::Result<Range> {
    let err = || syn::Error::new_spanned(e, "range must be positive, non_negative, finite, each_positive, between(LO, HI), or \"text\" for a hand-written check");
    match e {
        Expr::Lit(ExprLit { lit: Lit::Str(s), .. }) => Ok(Range::Text(s.value())),
        Expr::Path(p) => match p.path.get_ident().map(|i| i.to_string()).as_deref() {
            Some("positive") => Ok(Range::Positive),
            Some("non_negative") => Ok(Range::NonNegative),
            Some("finite") => Ok(Range::Finite),
            Some("each_positive") => Ok(Range::EachPositive),
            _ => Err(err()),
        },
        Expr::Call(c) if matches!(&*c.func, Expr::Path(p) if p.path.is_ident("between")) && c.args.len() == 2 => {
            let lo = number(&c.args[0]).ok_or_else(|| syn::Error::new_spanned(&c.args[0], "between needs number literals"))?;
            let hi = number(&c.args[1]).ok_or_else(|| syn::Error::new_spanned(&c.args[1], "between needs number literals"))?;
            Ok(Range::Between(lo, hi))
        }
        _ => Err(err()),
    }
}

/// An f64 as tokens; a negative value is a negated literal (a literal has no sign).
fn f64_tokens(v: f64) -> TokenStream {
    if v < 0.0 {
        let a = -v;
        quote!(-#a)
    } else {
        quote!(#v)
    }
}

/// The text of a default written as a literal: numbers as `{}` prints an f64
/// (`80_000.0` is `80000`), booleans as written.
fn literal_text(e: &Expr) -> Option<String> {
    if let Expr::Lit(ExprLit { lit: Lit::Bool(b), .. }) = e {
        return Some(b.value.to_string());
    }
    number(e).map(|v| format!("{v}"))
}

/// The `///` lines of a field, trimmed and joined by spaces.
fn doc_text(attrs: &[Attribute]) -> String {
    let mut lines = Vec::new();
    for a in attrs {
        if let syn::Meta::NameValue(nv) = &a.meta {
            if nv.path.is_ident("doc") {
                if let Expr::Lit(ExprLit { lit: Lit::Str(s), .. }) = &nv.value {
                    let l = s.value().trim().to_string();
                    if !l.is_empty() {
                        lines.push(l);
                    }
                }
            }
        }
    }
    lines.join(" ")
}

impl Param {
    /// Parses one field; every field must carry `#[param]` and a doc line, so
    /// the table can never miss one.
    pub fn parse(f: &Field) -> syn::Result<Param> {
        let ident = f.ident.clone().ok_or_else(|| syn::Error::new_spanned(f, "node kinds have named fields"))?;
        let (mut unit, mut range, mut default, mut default_text) = (None, None, None, None);
        let mut varies = false;
        let mut typical = None;
        let mut found = false;
        let mut attrs = Vec::new();
        for a in &f.attrs {
            if !a.path().is_ident("param") {
                attrs.push(a.clone());
                continue;
            }
            found = true;
            // One key per arm: later keys (`varies`, `typical`) are new arms here.
            a.parse_nested_meta(|m| {
                if m.path.is_ident("unit") {
                    unit = Some(m.value()?.parse::<LitStr>()?.value());
                } else if m.path.is_ident("range") {
                    range = Some(parse_range(&m.value()?.parse::<Expr>()?)?);
                } else if m.path.is_ident("default") {
                    default = Some(if m.input.peek(syn::Token![=]) { Default_::Value(m.value()?.parse::<Expr>()?) } else { Default_::Type });
                } else if m.path.is_ident("default_text") {
                    default_text = Some(m.value()?.parse::<LitStr>()?.value());
                } else if m.path.is_ident("varies") {
                    varies = true;
                } else if m.path.is_ident("typical") {
                    let e = m.value()?.parse::<Expr>()?;
                    match parse_range(&e)? {
                        Range::Between(lo, hi) if lo < hi => typical = Some((lo, hi)),
                        _ => return Err(syn::Error::new_spanned(&e, "typical = between(LO, HI), LO < HI: the physiological range")),
                    }
                } else {
                    return Err(m.error("unknown key; #[param] takes unit, range, default, default_text, varies, typical"));
                }
                Ok(())
            })?;
        }
        if !found {
            return Err(syn::Error::new_spanned(&ident, "every field of a node kind needs #[param(unit = ..., range = ...)] (it feeds the parameter table)"));
        }
        let unit = unit.ok_or_else(|| syn::Error::new_spanned(&ident, "#[param] needs unit = \"...\" (\"-\" when dimensionless)"))?;
        let range = range.ok_or_else(|| syn::Error::new_spanned(&ident, "#[param] needs range = ..."))?;
        let is_option = option_inner(&f.ty).is_some();
        let default = match default {
            Some(d) => d,
            None if is_option => Default_::Type,
            None => Default_::Required,
        };
        let default_text = match (default_text, &default) {
            (Some(t), _) => t,
            (None, Default_::Required) => "required".into(),
            (None, Default_::Type) if is_option => "None".into(),
            (None, Default_::Value(e)) if literal_text(e).is_some() => literal_text(e).unwrap_or_default(),
            (None, _) => return Err(syn::Error::new_spanned(&ident, "give default_text = \"...\": this default is not a literal")),
        };
        let doc = doc_text(&f.attrs);
        if doc.is_empty() {
            return Err(syn::Error::new_spanned(&ident, "document the field with a `///` line (it is the table's description)"));
        }
        Ok(Param { ident, ty: f.ty.clone(), unit, range, default, default_text, doc, varies, typical, attrs, vis: f.vis.clone() })
    }

    pub fn name(&self) -> String {
        self.ident.to_string()
    }

    fn default_fn(&self) -> Ident {
        quote::format_ident!("__phonate_default_{}", self.ident)
    }

    /// The field as it goes back into the struct, with its serde default.
    pub fn field(&self, self_ty: &Ident) -> TokenStream {
        let (ident, ty, vis, attrs) = (&self.ident, &self.ty, &self.vis, &self.attrs);
        let serde = match &self.default {
            Default_::Required => quote!(),
            Default_::Type => quote!(#[serde(default)]),
            Default_::Value(_) => {
                let path = format!("{}::{}", self_ty, self.default_fn());
                quote!(#[serde(default = #path)])
            }
        };
        quote! { #(#attrs)* #serde #vis #ident: #ty }
    }

    /// The hidden function serde calls for a missing field.
    pub fn default_item(&self) -> TokenStream {
        let Default_::Value(e) = &self.default else { return quote!() };
        let (f, ty) = (self.default_fn(), &self.ty);
        quote! {
            #[doc(hidden)]
            fn #f() -> #ty { #e }
        }
    }

    /// The value in `Default::default()`; None for a required field.
    pub fn default_value(&self) -> Option<TokenStream> {
        match &self.default {
            Default_::Required => None,
            Default_::Type => Some(quote!(::core::default::Default::default())),
            Default_::Value(_) => {
                let f = self.default_fn();
                Some(quote!(Self::#f()))
            }
        }
    }

    pub fn info(&self) -> TokenStream {
        let (name, unit, range, default, doc) = (self.name(), &self.unit, self.range.text(), &self.default_text, &self.doc);
        let varies = self.varies;
        let typical = match self.typical {
            Some((lo, hi)) => {
                let (lo, hi) = (f64_tokens(lo), f64_tokens(hi));
                quote!(::core::option::Option::Some((#lo, #hi)))
            }
            None => quote!(::core::option::Option::None),
        };
        quote! { ::phonate_core::ParamInfo { name: #name, unit: #unit, range: #range, default: #default, doc: #doc, varies: #varies, typical: #typical } }
    }

    /// The range cell: the declared range, and the typical one when declared.
    fn range_cell(&self) -> String {
        match self.typical {
            Some((lo, hi)) => format!("{} (typical {lo} to {hi})", self.range.text()),
            None => self.range.text(),
        }
    }

    /// The typical-range warning of this field, pushing into `warnings`.
    pub fn typical_check(&self) -> TokenStream {
        let Some((lo, hi)) = self.typical else { return quote!() };
        let (ident, name, unit) = (&self.ident, self.name(), &self.unit);
        let (lo, hi) = (f64_tokens(lo), f64_tokens(hi));
        quote! { ::phonate_core::spec::typical_check(&mut warnings, #name, &self.#ident, #lo, #hi, #unit); }
    }

    /// One row of the rustdoc table.
    pub fn doc_row(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|");
        format!("| `{}` | {} | {} | {} | {} |", self.name(), cell(&self.unit), cell(&self.range_cell()), cell(&self.default_text), cell(&self.doc))
    }

    /// The declared range check, pushing into `checks` (Option fields when Some).
    pub fn check(&self) -> TokenStream {
        let (ident, name) = (&self.ident, self.name());
        let call = match &self.range {
            Range::Text(_) => return quote!(),
            Range::Positive => quote!(checks.positive(#name, *v);),
            Range::NonNegative => quote!(checks.non_negative(#name, *v);),
            Range::Finite => quote!(checks.finite(#name, *v);),
            Range::Between(lo, hi) => {
                let (lo, hi) = (f64_tokens(*lo), f64_tokens(*hi));
                quote!(checks.range(#name, *v, #lo, #hi);)
            }
            Range::EachPositive => quote!(checks.each_positive(#name, v);),
        };
        if option_inner(&self.ty).is_some() {
            quote! { if let ::core::option::Option::Some(v) = &self.#ident { #call } }
        } else {
            quote! { { let v = &self.#ident; #call } }
        }
    }
}

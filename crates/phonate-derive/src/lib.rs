//! phonate-derive: the `#[node(...)]` attribute, one declaration per node kind.
//!
//! From a struct whose fields carry `#[param(...)]` and a `///` line it writes
//! the serde derives (`deny_unknown_fields`, a default per field), `Default`
//! (when no field is required), the parameter table and `NodeInfo`, its
//! `inventory` registration, the declared range checks (`param_checks`), the
//! warnings of the declared typical ranges (`param_typical`) and the
//! `#[typetag::serde(name = ...)]` impl of `NodeSpec`, which calls the
//! hand-written `BuildElement` impl. Use it as `#[phonate_core::node(...)]`;
//! `docs/writing-a-node.md` shows every key.

mod field;

use field::Param;
use proc_macro::TokenStream;
use proc_macro2::TokenStream as Tokens;
use quote::quote;
use syn::{parse_macro_input, Expr, ItemStruct, LitBool, LitStr};

/// The keys of `#[node(...)]`.
#[derive(Default)]
struct NodeArgs {
    kind: Option<LitStr>,
    summary: Option<LitStr>,
    citation: Option<LitStr>,
    ports: Option<Expr>,
    ports_conduct: Option<LitBool>,
    example: Option<LitStr>,
    set_replaces: Option<Expr>,
}

impl NodeArgs {
    fn parse(args: TokenStream) -> syn::Result<NodeArgs> {
        let mut a = NodeArgs::default();
        let parser = syn::meta::parser(|m| {
            if m.path.is_ident("kind") {
                a.kind = Some(m.value()?.parse()?);
            } else if m.path.is_ident("summary") {
                a.summary = Some(m.value()?.parse()?);
            } else if m.path.is_ident("citation") {
                a.citation = Some(m.value()?.parse()?);
            } else if m.path.is_ident("ports") {
                a.ports = Some(m.value()?.parse()?);
            } else if m.path.is_ident("ports_conduct") {
                a.ports_conduct = Some(m.value()?.parse()?);
            } else if m.path.is_ident("example") {
                a.example = Some(m.value()?.parse()?);
            } else if m.path.is_ident("set_replaces") {
                a.set_replaces = Some(m.value()?.parse()?);
            } else {
                return Err(m.error("unknown key; #[node] takes kind, summary, citation, ports, ports_conduct, example, set_replaces"));
            }
            Ok(())
        });
        syn::parse::Parser::parse(parser, args)?;
        Ok(a)
    }
}

fn required<T>(v: Option<T>, key: &str) -> syn::Result<T> {
    v.ok_or_else(|| syn::Error::new(proc_macro2::Span::call_site(), format!("#[node] needs {key} = ...")))
}

/// Declares a node kind; see the crate docs and `docs/writing-a-node.md`.
#[proc_macro_attribute]
pub fn node(args: TokenStream, item: TokenStream) -> TokenStream {
    let args = match NodeArgs::parse(args) {
        Ok(a) => a,
        Err(e) => return e.to_compile_error().into(),
    };
    let item = parse_macro_input!(item as ItemStruct);
    expand(args, item).unwrap_or_else(|e| e.to_compile_error()).into()
}

fn expand(args: NodeArgs, item: ItemStruct) -> syn::Result<Tokens> {
    if !item.generics.params.is_empty() {
        return Err(syn::Error::new_spanned(&item.generics, "a node kind has no generics (NodeSpec is a trait object)"));
    }
    let syn::Fields::Named(named) = &item.fields else {
        return Err(syn::Error::new_spanned(&item, "a node kind is a struct with named fields (`{}` when it has none)"));
    };
    let params = named.named.iter().map(Param::parse).collect::<syn::Result<Vec<_>>>()?;
    let kind = required(args.kind, "kind")?;
    let summary = required(args.summary, "summary")?;
    let citation = required(args.citation, "citation")?;
    let ports = required(args.ports, "ports")?;
    let example = required(args.example, "example")?;
    let ports_conduct = args.ports_conduct.map(|b| b.value).unwrap_or(true);
    let set_replaces = args.set_replaces.map(|e| quote!(#e)).unwrap_or(quote!(&[]));

    let ident = &item.ident;
    let (vis, attrs) = (&item.vis, &item.attrs);
    let fields = params.iter().map(|p| p.field(ident));
    let default_items = params.iter().map(Param::default_item);
    let infos = params.iter().map(Param::info);
    let checks = params.iter().map(Param::check);
    let typical_checks = params.iter().map(Param::typical_check);
    let docs = rustdoc(&params, &example.value());

    // `Default` only when every field has one (a required field has no neutral value).
    let defaults: Option<Vec<Tokens>> = params.iter().map(|p| p.default_value().map(|v| (&p.ident, v))).map(|o| o.map(|(i, v)| quote!(#i: #v))).collect();
    let default_impl = defaults.map(|d| {
        quote! {
            impl ::core::default::Default for #ident {
                fn default() -> Self {
                    #ident { #(#d),* }
                }
            }
        }
    });

    Ok(quote! {
        #(#attrs)*
        #(#[doc = #docs])*
        #[derive(::serde::Serialize, ::serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #vis struct #ident {
            #(#fields),*
        }

        impl #ident {
            #(#default_items)*

            /// The static description of this kind: tag, ports, parameter table, example.
            pub fn node_info() -> ::phonate_core::NodeInfo {
                ::phonate_core::NodeInfo {
                    kind: #kind,
                    summary: #summary,
                    citation: #citation,
                    ports: #ports,
                    ports_conduct: #ports_conduct,
                    params: &[#(#infos),*],
                    example: #example,
                    set_replaces: #set_replaces,
                }
            }

            /// The problems of the declared ranges (every field, Option fields when set).
            pub fn param_checks(&self) -> ::phonate_core::spec::Checks {
                let mut checks = ::phonate_core::spec::Checks::default();
                #(#checks)*
                checks
            }

            /// Warnings for values outside the declared typical ranges.
            pub fn param_typical(&self) -> ::std::vec::Vec<::phonate_core::spec::FieldProblem> {
                #[allow(unused_mut)]
                let mut warnings = ::std::vec::Vec::new();
                #(#typical_checks)*
                warnings
            }
        }

        #default_impl

        ::phonate_core::inventory::submit! { ::phonate_core::NodeKind { info: #ident::node_info } }

        #[typetag::serde(name = #kind)]
        impl ::phonate_core::NodeSpec for #ident {
            fn info(&self) -> ::phonate_core::NodeInfo {
                Self::node_info()
            }
            fn build(&self, ctx: &::phonate_core::BuildCtx) -> ::core::result::Result<::std::boxed::Box<dyn ::phonate_core::Element>, ::std::vec::Vec<::phonate_core::spec::FieldProblem>> {
                ::phonate_core::spec::BuildElement::build_element(self, ctx, self.param_checks())
            }
            fn port_area_cm2(&self, ctx: &::phonate_core::BuildCtx, port: usize) -> ::core::option::Option<f64> {
                ::phonate_core::spec::BuildElement::offered_area_cm2(self, ctx, port)
            }
            fn declared_problems(&self) -> ::std::vec::Vec<::phonate_core::spec::FieldProblem> {
                self.param_checks().problems
            }
            fn typical_warnings(&self) -> ::std::vec::Vec<::phonate_core::spec::FieldProblem> {
                self.param_typical()
            }
        }
    })
}

/// The parameter table and the example, appended to the struct's rustdoc.
fn rustdoc(params: &[Param], example: &str) -> Vec<String> {
    let mut v = vec![String::new(), "# Parameters".into(), String::new()];
    if params.is_empty() {
        v.push("No fields.".into());
    } else {
        v.push("| field | unit | range | default | description |".into());
        v.push("|---|---|---|---|---|".into());
        v.extend(params.iter().map(Param::doc_row));
    }
    v.extend([String::new(), "```ron".into(), example.into(), "```".into()]);
    v.into_iter().map(|l| if l.is_empty() { l } else { format!(" {l}") }).collect()
}

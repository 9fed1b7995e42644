//! `mbd_macros::model!("path.mbd")`: compiles a model where the macro is invoked, into a module
//! named after the file. A thin wrapper over [`mbd_compiler::compile`]; all logic lives
//! there. The path is relative to the invoking crate's manifest directory; the file is tracked,
//! so editing it rebuilds. A model with errors becomes a `compile_error!` carrying the rendered
//! diagnostics.
//!
//! ```text
//! mbd_macros::model!("models/pendulum.mbd");
//! let model = pendulum::model(&pendulum::Params::default())?;
//! ```

use proc_macro::TokenStream;
use quote::quote;

/// Compiles the `.mbd` file at the given path into `pub mod <file stem> { ... }`, for a crate
/// that depends on `mbd-runtime`.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    model_reaching(input, mbd_compiler::emit::RUNTIME_PATH)
}

/// [`model!`] for a crate that depends on the `mbd` facade only: the generated code reaches
/// the runtime as `::mbd::runtime`. Re-exported as `mbd::model!`.
#[doc(hidden)]
#[proc_macro]
pub fn model_through_facade(input: TokenStream) -> TokenStream {
    model_reaching(input, "::mbd::runtime")
}

fn model_reaching(input: TokenStream, runtime: &str) -> TokenStream {
    let path: syn::LitStr = match syn::parse(input) {
        Ok(p) => p,
        Err(e) => return e.to_compile_error().into(),
    };
    expand(&path, runtime)
        .unwrap_or_else(|message| quote!(::core::compile_error!(#message);))
        .into()
}

fn expand(lit: &syn::LitStr, runtime: &str) -> Result<proc_macro2::TokenStream, String> {
    let relative = lit.value();
    let dir = std::env::var("CARGO_MANIFEST_DIR")
        .map_err(|_| "CARGO_MANIFEST_DIR is not set".to_string())?;
    let path = std::path::Path::new(&dir).join(&relative);
    let text = mbd_compiler::read::read_text(&path, mbd_compiler::read::MODEL_LIMIT)
        .map_err(|e| format!("cannot read {relative}: {e}"))?;
    let code = mbd_compiler::compile(
        &mbd_compiler::Source::new(relative.clone(), text),
        mbd_compiler::Style::Plain,
        &mbd_compiler::Target::Runtime(runtime.to_string()),
    )
    .map_err(|e| e.to_string())?;
    let tokens: proc_macro2::TokenStream = code
        .parse()
        .map_err(|e| format!("generated code for {relative} does not tokenize: {e}"))?;
    let stem = path
        .file_stem()
        .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
    // The stem as the module's name, raw if it is a keyword (`type.mbd`: `r#type`).
    let name = mbd_compiler::emit::names::unique_idents([stem.as_str()]).remove(0);
    let tracked = path.to_string_lossy().into_owned();
    let doc = format!(" The model compiled from `{relative}`.");
    Ok(quote! {
        #[doc = #doc]
        #[allow(clippy::all, reason = "generated")]
        pub mod #name {
            #tokens
            const _: &[u8] = include_bytes!(#tracked);
        }
    })
}

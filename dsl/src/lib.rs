//! The `.mbd` model language: grammar, AST, parser, pretty printer.

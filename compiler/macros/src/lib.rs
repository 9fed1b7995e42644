//! `mbd::model!("path.mbd")`: compiles a model at build time. A thin wrapper over
//! `mbd-compiler`; all logic lives there. (The macro itself lands with code generation.)

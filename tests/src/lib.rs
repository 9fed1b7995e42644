//! End-to-end tests of mbd. The tests live in `tests/`; this library holds their shared helpers.

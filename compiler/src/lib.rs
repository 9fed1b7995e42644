//! The mbd compiler: checks `.mbd` models and (to come) derives and emits their simulators.

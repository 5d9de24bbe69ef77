//! Analytic and robustness tests of the reference path tracer, in one test binary.
//! Every tolerance is stated next to its assertion, derived from the estimator's standard
//! error (4 sigma unless said otherwise) plus any quadrature error of the expected value.

mod beer_lambert;
mod common;
mod furnace;
mod integrating_sphere;
mod penumbra;
mod plane_lights;
mod robustness;
mod semi_infinite;
mod slab_single_scattering;
mod surface_bounces;

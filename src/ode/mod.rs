//! The hybrid layer: integrators, zero crossings and the hybrid atomic wrapper.

//! Continuous systems `ẋ = f(t, x)` with a state of compile-time size `N`.

use nalgebra::SVector;

/// A continuous-time system `ẋ = f(t, x)`, in the style of `ode_solvers`.
///
/// The state has `N` components stored on the stack in an [`SVector`]. Time and state are
/// units-free as far as the integrators are concerned: `t` is in whatever unit the model uses
/// (the powertrain models use seconds), and `dx` must be expressed per that time unit.
///
/// Any closure `Fn(f64, &SVector<f64, N>, &mut SVector<f64, N>)` is an `OdeSystem<N>` through a
/// blanket implementation (annotate the closure's argument types so `N` can be inferred).
pub trait OdeSystem<const N: usize> {
    /// Writes the time derivative of the state `x` at time `t` into `dx`.
    ///
    /// Implementations should overwrite every component of `dx` and must not allocate if they
    /// are to be used in allocation-free integration loops.
    fn derivative(&self, t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>);
}

impl<const N: usize, F> OdeSystem<N> for F
where
    F: Fn(f64, &SVector<f64, N>, &mut SVector<f64, N>),
{
    fn derivative(&self, t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>) {
        self(t, x, dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector2;

    struct Oscillator {
        omega: f64,
    }

    impl OdeSystem<2> for Oscillator {
        fn derivative(&self, _t: f64, x: &SVector<f64, 2>, dx: &mut SVector<f64, 2>) {
            dx[0] = x[1];
            dx[1] = -self.omega * self.omega * x[0];
        }
    }

    fn eval<const N: usize, S: OdeSystem<N> + ?Sized>(
        sys: &S,
        t: f64,
        x: SVector<f64, N>,
    ) -> SVector<f64, N> {
        let mut dx = SVector::zeros();
        sys.derivative(t, &x, &mut dx);
        dx
    }

    #[test]
    fn struct_implements_ode_system() {
        let dx = eval(&Oscillator { omega: 2.0 }, 0.0, Vector2::new(1.0, 3.0));
        assert_relative_eq!(dx, Vector2::new(3.0, -4.0));
    }

    #[test]
    fn closure_implements_ode_system() {
        let decay = |t: f64, x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>| dx[0] = -x[0] + t;
        let dx = eval(&decay, 2.0, SVector::<f64, 1>::new(0.5));
        assert_relative_eq!(dx[0], 1.5);
    }

    #[test]
    fn trait_objects_are_supported() {
        let sys: &dyn OdeSystem<2> = &Oscillator { omega: 1.0 };
        let dx = eval(sys, 0.0, Vector2::new(1.0, 0.0));
        assert_relative_eq!(dx, Vector2::new(0.0, -1.0));
    }
}

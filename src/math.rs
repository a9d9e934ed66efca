//! Transcendental functions through the `libm` crate on every target, so that native and WebAssembly builds
//! compute bit-identical fields (the platform's `sin`, `cos`, … differ in the last bit between glibc and the
//! wasm32 runtime; `+ − × ÷ √` are exact IEEE operations everywhere already).

/// `f64` methods named after the standard ones, computed by `libm`.
pub trait PortableMath {
    fn psin(self) -> f64;
    fn pcos(self) -> f64;
    fn psin_cos(self) -> (f64, f64);
    fn patan2(self, x: f64) -> f64;
    fn pacos(self) -> f64;
    fn pcbrt(self) -> f64;
}

impl PortableMath for f64 {
    fn psin(self) -> f64 {
        libm::sin(self)
    }
    fn pcos(self) -> f64 {
        libm::cos(self)
    }
    fn psin_cos(self) -> (f64, f64) {
        libm::sincos(self)
    }
    fn patan2(self, x: f64) -> f64 {
        libm::atan2(self, x)
    }
    fn pacos(self) -> f64 {
        libm::acos(self)
    }
    fn pcbrt(self) -> f64 {
        libm::cbrt(self)
    }
}

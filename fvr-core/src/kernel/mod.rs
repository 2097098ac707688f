pub mod pswf;
pub mod quadrature;

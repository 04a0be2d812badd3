//! The vision stage (section 3.4, Eq. 24, Fig. 18, 19, 21, Table 4): the value plane
//! ([`value`]), the Gaussian pyramid and its in-between shrinks ([`pyramid`]), masked
//! zero-mean NCC of rotated and scaled templates ([`ncc`]), the coarse sweep's
//! numerators by FFT ([`spectral`]), the coarse-to-fine search ([`search`]), locating
//! every part of a scene ([`locate`]), the picture of what was found ([`overlay`]),
//! camera calibration ([`calibrate`]), stage inspection ([`inspect`]), and synthetic
//! bin scenes with known truth ([`scene`]).

pub mod calibrate;
pub mod inspect;
pub mod locate;
pub mod ncc;
pub mod overlay;
pub mod pyramid;
pub mod scene;
pub mod search;
pub mod spectral;
pub mod value;

//! One module per subcommand.

pub mod analyse;
pub mod bench;
pub mod check;
pub mod contact;
pub mod demo;
pub mod export;
pub mod fit;
pub mod import;
pub mod layers;
pub mod plot;
pub mod profile;
pub mod run;
pub mod study;
pub mod sweep;

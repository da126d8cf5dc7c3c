//! One module per subcommand.

pub mod bench;
pub mod contact;
pub mod layers;
pub mod profile;
pub mod run;

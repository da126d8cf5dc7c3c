//! One module per subcommand.

pub mod bench;
pub mod contact;
pub mod run;

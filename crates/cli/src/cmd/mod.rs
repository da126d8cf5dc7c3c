//! One module per subcommand.

pub mod contact;
pub mod run;

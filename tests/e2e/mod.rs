mod cli;
mod run;
mod util;

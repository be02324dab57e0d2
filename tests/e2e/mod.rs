mod cli;
mod run;
mod survive;
mod util;

mod boundary;
mod cli;
mod plot;
mod run;
mod survive;
mod util;

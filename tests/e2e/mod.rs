mod boundary;
mod cli;
mod drilling;
mod plot;
mod run;
mod survive;
mod util;

mod boundary;
mod cli;
mod converge;
mod drilling;
mod plot;
mod run;
mod survive;
mod util;

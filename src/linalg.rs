//! Small dense helpers over faer used by the solvers.

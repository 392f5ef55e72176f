//! Dense linear-algebra kernels: ordered Schur forms, Riccati, Lyapunov and Sylvester equations.

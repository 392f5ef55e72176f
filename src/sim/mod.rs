//! Time simulation: exact zero-order-hold discretization, road profiles, response metrics.

//! Model reduction: Hankel singular values, balanced truncation, optimal Hankel-norm approximation.

//! Half-car vehicle models: rigid with pulled-out parametric uncertainty, flexible beam body.

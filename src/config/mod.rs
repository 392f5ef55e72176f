//! TOML configuration: raw schema, validation into a typed specification, overrides.

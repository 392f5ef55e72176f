//! Output writers: CSV, JSON, tables and progress.

"""File boundary of saropt: the only package (besides workflow scripts) that opens files."""

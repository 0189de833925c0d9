"""File input and output: the only part of chitah that touches files."""

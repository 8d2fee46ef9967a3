"""Top-level diagrams and scenario files of hid_drake."""

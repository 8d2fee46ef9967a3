"""Robot and scene models shipped with hid_drake (see package.xml)."""

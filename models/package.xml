<?xml version="1.0"?>
<package format="2">
  <name>hid_drake_models</name>
  <version>0.1.0</version>
  <description>Robot and scene models of hid_drake.</description>
  <maintainer email="maintainers@users.noreply.example">hid_drake maintainers</maintainer>
  <license>BSD-3-Clause</license>
</package>

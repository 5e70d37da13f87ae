<?xml version="1.0"?>
<package format="2">
  <name>biped_drake</name>
  <version>0.1.0</version>
  <description>Models of the Fujimoto &amp; Kawamura (1998) biped (Table 2).</description>
  <maintainer email="biped_drake@example.org">biped_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>

<?xml version="1.0"?>
<initialize name="as-loaded" version="2.0">
  <position frame="ECEF"><x unit="FT">20925646.32546</x><y unit="FT">0</y><z unit="FT">0</z>
  </position>
  <orientation unit="RAD" frame="LOCAL"><roll>0</roll><pitch>0</pitch><yaw>0</yaw></orientation>
</initialize>

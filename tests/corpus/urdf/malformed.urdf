<?xml version="1.0"?>
<robot name="broken">
  <link name="payload">
    <inertial>
      <mass value="10"/>
  </link>
</robot>

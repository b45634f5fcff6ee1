<?xml version="1.0"?>
<robot name="no_inertial">
  <link name="payload">
    <visual><geometry><box size="0.2 0.2 0.2"/></geometry></visual>
  </link>
</robot>

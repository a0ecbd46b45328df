<launch>
  <!-- The C++ PCL mesh node: /friction/cloud -> /friction/mesh + /friction/mesh_marker. -->
  <arg name="triangle_pixel_size" default="1" doc="triangle edge in image pixels [px]"/>
  <arg name="angle_tolerance" default="0.2" doc="edges seen more obliquely than this are shadows [rad]"/>
  <arg name="distance_tolerance" default="-1.0" doc="max depth jump along an edge [m]; negative: off"/>
  <arg name="max_edge_length" default="0.1" doc="longest triangle edge [m]; 0: off"/>
  <node pkg="friction_walk" type="friction_mesh_node" name="friction_mesh" output="screen">
    <param name="triangle_pixel_size" value="$(arg triangle_pixel_size)"/>
    <param name="angle_tolerance" value="$(arg angle_tolerance)"/>
    <param name="distance_tolerance" value="$(arg distance_tolerance)"/>
    <param name="max_edge_length" value="$(arg max_edge_length)"/>
  </node>
</launch>

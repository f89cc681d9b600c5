# A puzzle piece as a collision object of the motion planner's scene.
string id                    # piece / blob id, e.g. "3"; unique in the scene
string shape                 # shape name from config/puzzle.yaml (footprint prism); "" = unknown,
                             # modelled as the cylinder enclosing the largest footprint of its colour
string colour                # colour name from config/puzzle.yaml (used when shape is "")
geometry_msgs/Pose pose      # pose of the piece's base centre in the world frame (m, quaternion)

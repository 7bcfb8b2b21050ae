# usage: python -m maya_mj.bridge.score [planner=basic|module:function|port] [scenarios=cut_in,merge,...] [out=score.json]
# The seeded scenario suite for ego planners (see the module's docstring): collisions,
# red-light and lane violations, time off the road, progress, comfort, completion.

planner: basic       # basic (the baseline), module:function, or port (an outside process)
scenarios: null      # a list of names (default: all of them)
out: null            # write the scores as JSON here
log_port: null       # for planner=port: the vehicle stream it reads (tcp://host:port)
control_port: null   # and the control port it drives

# Executive progress, published on htn/progress.
string phase                 # observe, plan, execute, examine, replan, done, failed, finished, stopped
string piece                 # blob being handled ("" none)
string message               # human-readable line
int32 inserted               # pieces inserted so far
int32 pieces                 # pieces in the scenario
int32 replans                # re-plans so far
int32 mistakes               # -1: the executive cannot tell a mistake (the referee counts them)
float64 plan_s               # wall seconds spent planning so far
float64 exec_s               # simulated seconds of execution so far

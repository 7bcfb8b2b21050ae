# usage: python -m maya_mj.bridge.online model=M.pt [episodes=10] [seconds=120] [confirm=2] [cut_ins=6] [scene=highway] [out=outputs/online/highway.json]
# The online scores of an exported model, with seer in the loop: lane-change detection
# latency, false alarms per vehicle-hour, predicted paths' errors, risk warnings.

model: ???                           # an exported seer model (python -m seer.export)
episodes: 10
seconds: 120.0                       # simulated, per episode
confirm: 2                           # frames a lane-change vote must hold to count
cut_ins: 6.0                         # inattentive lane changes a minute; 0: no stress traffic
scene: highway
out: outputs/online/highway.json

# usage: python -m seer.drift_response model=model.pt [out=drift.png] [json=drift.json]
# How an exported model reads a steady drift inside its lane at each speed and to each side:
# the probability of the lane change toward the drift at a window's last frame, for windows
# of the model's length and rate on a straight lane. A model that transfers answers a
# drift alike at every speed and on both sides (seer/drift_response.py says why).

model: ???                            # an exported model (python -m seer.export)
out: null                             # a picture (PNG) of the probabilities against the speed
json: null                            # the same figures as JSON
speeds: [1, 3, 6, 10, 15, 20, 25, 30] # m/s along the lane
drifts: [0.2, 0.3, 0.5]               # m/s across it, from the lane's centre

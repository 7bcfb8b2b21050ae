"""Where the simulator and the predictor meet: seer in the loop (online), the scoring suite,
the RL environments, the demo and the RESULTS report. Nothing under maya_mj outside this
package imports seer; seer imports none of it. Models come in through the exported-model
contract (seer.infer)."""

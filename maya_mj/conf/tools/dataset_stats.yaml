# usage: python -m maya_mj.dataset stats DIR [plot=DIR/stats.png]
# Class histograms, transitions, durations and drops, as tables and a plot.

data: ???        # the dataset folder (also the first bare argument)
plot: null       # where to write the plot (default DIR/stats.png)

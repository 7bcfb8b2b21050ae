"""seer: the LSTM/GRU driving-intention predictor (the "seer net" of Xing & Xiao, 2017)."""

import os
os.environ["OPENBLAS_NUM_THREADS"]="1"
import cProfile, pstats, time, numpy as np, fault_tolerance as ft, sys
sys.path.insert(0,"benchmarks")
from bench_smm import pose_targets
mech = ft.load("table2-7r")
X = pose_targets(mech, 21)
ft.self_motion(mech, X[0])
t=time.process_time()
for x in X[1:]: ft.self_motion(mech, x)
print("per target ms", (time.process_time()-t)/20*1e3)
pr=cProfile.Profile(); pr.enable()
for x in X[1:]: ft.self_motion(mech, x)
pr.disable()
st=pstats.Stats(pr); st.sort_stats("tottime").print_stats(25)

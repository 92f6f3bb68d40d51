import cProfile, pstats, sys, time
sys.path.insert(0, "benchmarks")
from threadpoolctl import threadpool_limits
import agents as B
from experiments.simulation import SocialPolicy, drive_engine
tom = sys.argv[1]; prec = sys.argv[2] if len(sys.argv) > 2 else "fixed"
n = int(sys.argv[3]) if len(sys.argv) > 3 else 1000
with threadpool_limits(limits=1, user_api="blas"):
    r = B.experiment(n, tom, precision=prec)
    drive_engine(SocialPolicy(r, 0))
    t = time.perf_counter(); drive_engine(SocialPolicy(r, 1)); dt = time.perf_counter() - t
    print("rate", 30 * n / dt)
    pr = cProfile.Profile(); pr.enable()
    for s in range(2, 5): drive_engine(SocialPolicy(r, s))
    pr.disable()
    pstats.Stats(pr).sort_stats(sys.argv[4] if len(sys.argv) > 4 else "tottime").print_stats(40)

# The offline probe of the sixteenth session (paths of that session's /tmp runs): the meta run's depth maps given the frozen map's right-minus-left mean log depth by a ramp in x.
import numpy as np, cv2, os, sys
from pathlib import Path
ps=sys.argv[1]; src=Path('/tmp/exp/held')/ps if Path('/tmp/exp/held',ps).exists() else Path('/tmp/exp/dev')/ps
out=Path('/tmp/exp/skew')/ps; (out/'depth').mkdir(parents=True, exist_ok=True)
def asym(L):
    W=L.shape[1]; return L[:, W//2:].mean()-L[:, :W//2].mean()
for fm in sorted((src/'meta'/'depth').glob('*.png')):
    dm=cv2.imread(str(fm), cv2.IMREAD_UNCHANGED).astype(np.float64)/256
    df=cv2.imread(str(src/'none'/'depth'/fm.name), cv2.IMREAD_UNCHANGED).astype(np.float64)/256
    Lm=np.log(np.maximum(dm,1e-6)); Lf=np.log(np.maximum(df,1e-6))
    delta=asym(Lm)-asym(Lf); W=dm.shape[1]; u=np.arange(W)-(W-1)/2
    L2=Lm-(delta/(W/2))*u[None,:]
    cv2.imwrite(str(out/'depth'/fm.name), np.clip(np.round(np.exp(L2)*256),0,65535).astype(np.uint16))
os.system(f'cp /tmp/exp/hyb/{ps}/frozen0/poses_kitti.txt {out}/')

#!/usr/bin/env bash
# Held-out driving sequences 14 and 15 of town_fog, town_dusk and town_photo (no choice was made
# on them): the shipped model frozen, naive and meta online (filter off, depths saved; the road
# attitude filter applied offline at gains 0 and 0.02), and the classical baseline at 64x192 and
# at 128x416. Resumable (finished runs are kept). About 40 min on 2 cores.
#     bash experiments/heldout_vo.sh OUT && python experiments/heldout_table.py --collect OUT
set -uo pipefail
J=jaxvo; PY=python
CK=pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz
R=${1:?usage: heldout_vo.sh OUT}
for S in 14 15; do for P in fog dusk photo; do
  D=$($J synth --preset town_$P --seq $S --frames 600 --size 64x192 --quiet | tail -1)
  DN=$($J synth --preset town_$P --seq $S --frames 600 --quiet | tail -1)
  O=$R/${P}_$S; mkdir -p $O
  echo "== $P $S $D $DN $(date +%T)"
  [ -f $O/classical/metrics.json ] || $J baseline --seq $S --data $D --out $O/classical --no-progress > /dev/null
  [ -f $O/classical416/metrics.json ] || $J baseline --seq $S --data $DN --out $O/classical416 --no-progress > /dev/null
  for M in none meta naive; do
    [ -f $O/$M/metrics.json ] || $J adapt --seq $S --data $D --ckpt $CK --online $M --set adapt.ground_attitude=off \
        --save-depth --out $O/$M --no-progress > $O/$M.log 2>&1
    $PY "$(dirname "$0")/ground_offline.py" $O/$M $O/$M/poses_kitti.txt $D/poses/$S.txt \
        --calib $D/sequences/$S/calib.txt --gains 0,0.02 > $O/$M/ground.jsonl
    echo "$M $(date +%T)"; cat $O/$M/ground.jsonl
  done
done; done
echo ALLDONE

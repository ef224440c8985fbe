#!/usr/bin/env bash
# Offline probe: the frozen network's poses refined against the adapted (meta online) depth.
set -uo pipefail
J=/work/main/.venv/bin/jaxvo; PY=/work/main/.venv/bin/python
CK=pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz
for PS in fog_14 dusk_14 photo_14 fog_15 dusk_15 photo_15 fog_09 dusk_10 photo_13 fog_10; do P=${PS%_*}; S=${PS#*_}
  if [ -d /tmp/exp/held/$PS ]; then SRC=/tmp/exp/held/$PS; else SRC=/tmp/exp/dev/$PS; fi
  D=$($J synth --preset town_$P --seq $S --frames 600 --size 64x192 --quiet | tail -1)
  O=/tmp/exp/hyb/$PS; mkdir -p $O
  [ -f $O/frozen0/metrics.json ] || $J adapt --seq $S --data $D --ckpt $CK --online none --set adapt.refine_levels=0 --set adapt.refine_lateral_zero=off \
      --set adapt.ground_attitude=off --out $O/frozen0 --no-progress > $O/frozen0.log 2>&1
  for M in meta none; do
    H=$O/hyb_$M; mkdir -p $H; cp $O/frozen0/poses_kitti.txt $H/; ln -sfn $SRC/$M/depth $H/depth
    echo "$PS frozen poses + $M depth: $($PY /work/main/experiments/refine_offline.py $H $D/sequences/$S $D/poses/$S.txt 2>&1 | tail -1)"
  done
done
echo ALLDONE

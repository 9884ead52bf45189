"""TensorBoard scalars of runs, one line per tag, a value every EVERY env steps:
    python tb_scalars.py EVERY sgd/actor_loss,sgd/bc_gap RUN...   (reads RUN/tb/, the newest event file)"""
import struct, collections, glob, sys
from tensorboardX.proto import event_pb2
def read(path):
    out=collections.defaultdict(list)
    with open(path,'rb') as f:
        while True:
            h=f.read(8)
            if len(h)<8: break
            n=struct.unpack('Q',h)[0]; f.read(4); data=f.read(n); f.read(4)
            e=event_pb2.Event(); e.ParseFromString(data)
            for v in e.summary.value: out[v.tag].append((e.step, v.simple_value))
    return out
tags=sys.argv[2].split(',')
for run in sys.argv[3:]:
    d=read(sorted(glob.glob(f'{run}/tb/*'))[-1])
    print(run)
    for tag in tags:
        s=d.get(tag,[]); every=int(sys.argv[1])
        sel=[]; last=-10**9
        for st,v in s:
            if st-last>=every: sel.append((st,v)); last=st
        print(' ',tag, ' '.join(f'{st/1000:.0f}k:{v:.3g}' for st,v in sel))

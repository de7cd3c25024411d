#!/usr/bin/env python3
"""Writes assets/robots/panda/panda.urdf: Franka's published kinematics (the joint table of
../shared/reference/panda_fk_reference.json) with simple collision geometry fitted here.

For each link, the convex hull of the maker's collision-mesh vertices
(../shared/reference/panda_link_surface_points.json) is sampled on its surface, and a few
hand-placed cylinder axes are grown (assign each sample to the nearest cylinder, refit
extent and radius, repeat) until every sample lies inside one of them, plus a 2 mm margin.
Needs numpy and scipy. Run from the repository root:  python3 tools/fit_panda_collision.py
"""
import json, sys, numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation
rng=np.random.default_rng(1)
REF=sys.argv[1] if len(sys.argv)>1 else '../shared/reference'
OUT=sys.argv[2] if len(sys.argv)>2 else 'assets/robots/panda/panda.urdf'
d=json.load(open(REF+'/panda_link_surface_points.json'))
fk=json.load(open(REF+'/panda_fk_reference.json'))
# per link: list of (a, b) segment axes (cylinder axis line, initial extent)
C={
 'panda_link0':[((-0.154,0,0.06),(0.0,0,0.06)),((0,0,0),(0,0,0.14))],
 'panda_link1':[((0,0,-0.193),(0,0,0.0)),((0,-0.13,0),(0,0.056,0)),((0,0,-0.12),(0,-0.08,0))],
 'panda_link2':[((0,-0.195,0),(0,0,0)),((0,0,-0.056),(0,0,0.13)),((0,-0.12,0),(0,0,0.08))],
 'panda_link3':[((0,0,-0.122),(0,0,0)),((0.0825,-0.056,0),(0.0825,0.112,0)),((0,0,-0.08),(0.0825,0.05,0))],
 'panda_link4':[((0,0,-0.056),(0,0,0.112)),((-0.0825,-0.056,0),(-0.0825,0.125,0)),((0,0,0.06),(-0.0825,0.07,0))],
 'panda_link5':[((0,0,-0.266),(0,0,-0.18)),((0,-0.02,-0.22),(0,0.08,-0.02)),((0,0.0,0),(0,0.13,0))],
 'panda_link6':[((0,0,-0.045),(0,0,0.057)),((0.088,0,-0.045),(0.088,0,0.045)),((0,0,0),(0.088,0.03,0))],
 'panda_link7':[((0,0,0.051),(0,0,0.108)),((0.035,0.035,0.051),(0.035,0.035,0.108))],
 'panda_hand':[((0,-0.105,0.02),(0,0.101,0.02))],
 'panda_leftfinger':[((0,0.013,0),(0,0.013,0.055))],
}
def sample_hull(P,n=4000):
    h=ConvexHull(P); tri=P[h.simplices]
    area=0.5*np.linalg.norm(np.cross(tri[:,1]-tri[:,0],tri[:,2]-tri[:,0]),axis=1)
    idx=rng.choice(len(tri),n,p=area/area.sum())
    u=rng.random((n,2)); m=u.sum(1)>1; u[m]=1-u[m]
    t=tri[idx]; S=t[:,0]+u[:,:1]*(t[:,1]-t[:,0])+u[:,1:]*(t[:,2]-t[:,0])
    return np.vstack([P,S])
def cylcoords(S,a,b):
    a=np.array(a,float);b=np.array(b,float);ax=(b-a)/np.linalg.norm(b-a)
    t=(S-a)@ax; rad=np.linalg.norm(S-a-t[:,None]*ax,axis=1); return t,rad,ax,a
out={}
for k,v in d['links'].items():
    P=np.array(v['points']); S=sample_hull(P)
    cs=C[k]; fits=[]
    for a,b in cs:
        L=np.linalg.norm(np.subtract(b,a)); fits.append([0.0,L,0.055])
    for it in range(20):
        D=[]
        for (a,b),(t0,t1,r) in zip(cs,fits):
            t,rad,_,_=cylcoords(S,a,b)
            D.append(np.maximum(rad-r,0)+np.maximum(t0-t,0)+np.maximum(t-t1,0) + 1e-3*rad)
        asg=np.stack(D,1).argmin(1)
        for i,(a,b) in enumerate(cs):
            t,rad,_,_=cylcoords(S[asg==i],a,b)
            if len(t): fits[i]=[t.min(),t.max(),rad.max()]
    m=0.002
    vol=0; geo=[]
    for (a,b),(t0,t1,r) in zip(cs,fits):
        _,_,ax,a0=cylcoords(S[:1],a,b)
        t0-=m;t1+=m;r+=m
        c=a0+ax*(t0+t1)/2
        rot,_=Rotation.align_vectors([ax],[[0,0,1]])
        rpy=rot.as_euler('xyz')  # extrinsic xyz = URDF rpy
        geo.append(dict(xyz=[round(x,5) for x in c],rpy=[round(x,6) for x in rpy],radius=round(r,4),length=round(t1-t0,4)))
        vol+=np.pi*r*r*(t1-t0)
    print(k,file=sys.stderr,end=' ');print('vol %.5f'%vol,[(g['radius'],g['length']) for g in geo])
    out[k]=geo

def fmt(v): return ' '.join('%.6g'%x for x in v)
def coll(g): return '    <collision>\n      <origin xyz="%s" rpy="%s"/>\n      <geometry><cylinder radius="%.4f" length="%.4f"/></geometry>\n    </collision>\n'%(fmt(g['xyz']),fmt(g['rpy']),g['radius'],g['length'])
def mirror_y(g):
    R=Rotation.from_euler('xyz',g['rpy']).as_matrix(); ax=R[:,2]*np.array([1,-1,1])
    rot,_=Rotation.align_vectors([ax],[[0,0,1]])
    return dict(g,xyz=[g['xyz'][0],-g['xyz'][1],g['xyz'][2]],rpy=[round(x,6) for x in rot.as_euler('xyz')])
out['panda_rightfinger']=[mirror_y(g) for g in out['panda_leftfinger']]
mesh={'panda_link%d'%i:'link%d'%i for i in range(8)}; mesh['panda_hand']='hand'; mesh['panda_leftfinger']='finger'; mesh['panda_rightfinger']='finger'
x=['<?xml version="1.0"?>','<!-- Franka Emika Panda, written for postgrasp from Franka\'s published kinematics.',
   '     Collision geometry: cylinders fitted by tools/fit_panda_collision.py to enclose the convex hull',
   '     of each link\'s collision mesh. Visual meshes are referenced but not needed. -->','<robot name="panda">']
links=['panda_link%d'%i for i in range(9)]+['panda_hand','panda_hand_tcp','panda_leftfinger','panda_rightfinger']
for l in links:
    x.append('  <link name="%s">'%l)
    if l in mesh: x.append('    <visual><geometry><mesh filename="package://franka_description/meshes/visual/%s.dae"/></geometry></visual>'%mesh[l])
    for g in out.get(l,[]): x.append(coll(g).rstrip('\n'))
    x.append('  </link>')
for j in fk['urdf_joints']:
    x.append('  <joint name="%s" type="%s">'%(j['name'],j['type']))
    x.append('    <origin xyz="%s" rpy="%s"/>'%(fmt(j['origin_xyz']),' '.join(repr(v) for v in j['origin_rpy'])))
    x.append('    <parent link="%s"/>\n    <child link="%s"/>'%(j['parent'],j['child']))
    if j['type']!='fixed':
        x.append('    <axis xyz="%s"/>'%fmt(j['axis']))
        vel=0.2 if j['type']=='prismatic' else 2.175
        x.append('    <limit lower="%r" upper="%r" effort="87" velocity="%g"/>'%(j['limit'][0],j['limit'][1],vel))
    if 'mimic' in j: x.append('    <mimic joint="%s"/>'%j['mimic'])
    x.append('  </joint>')
x.append('</robot>')
open(OUT,'w').write('\n'.join(x)+'\n')

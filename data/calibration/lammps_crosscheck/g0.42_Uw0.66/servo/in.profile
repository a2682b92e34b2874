dimension 2
units lj
atom_style sphere
atom_modify map array
boundary p f p
comm_modify vel yes
read_data packing.data
neighbor 0.2 bin
neigh_modify delay 0 every 1 check yes exclude type 2 2 exclude type 3 3 exclude type 2 3
pair_style gran/hooke/history 1000.0 500.0 3.382859561048384 0.0 0.4 0
pair_coeff * *
timestep 0.0009966975944204466
group free type 1
group bot type 2
group top type 3
fix 1 free nve/sphere disc
fix 2 bot move linear -0.66 0 0
fix 3 top move linear 0.66 0 0
variable fbuf atom mass*0.42*(-exp(-0.5*(y-(0.0)-25.0)^2)+exp(-0.5*(y-(0.0)+25.0)^2))
fix 5 free addforce 0.0 v_fbuf 0.0
compute fbot bot reduce sum fx fy
compute ftop top reduce sum fx fy
variable pwall equal (c_ftop[2]-c_fbot[2])/(2*lx)
variable gap equal xcm(top,y)-xcm(bot,y)
# transient with both walls servoed to P_w = 1.0 (the mean of the two walls' normal
# stresses), moving oppositely in y at v = +-gain (P - P_w), as our normal_control = "both"
variable gain equal 0.02
variable vs equal v_gain*(v_pwall-1.0)
variable vsn equal -v_vs
variable uw equal 0.66
variable muw equal -0.66
unfix 2
unfix 3
fix 2 bot move variable NULL NULL NULL v_muw v_vsn NULL
fix 3 top move variable NULL NULL NULL v_uw v_vs NULL
fix 4 all enforce2d
fix 12 all ave/time 100 100 10000 v_pwall v_gap file transient.dat
thermo_style custom step v_pwall v_gap
thermo 20000
# transient: 201000 steps (200.336 time units)
run 100500
variable gain equal 0.005
run 100500
# the walls fixed in y at the gap reached, moving at +-U_w along x
unfix 2
unfix 3
unfix 4
fix 2 bot move linear -0.66 0 0
fix 3 top move linear 0.66 0 0
fix 4 all enforce2d
unfix 12
# averaging: 24 blocks of 50250 steps, one sample every 201 steps
compute s free stress/atom NULL
variable mvx atom mass*vx
compute bins free chunk/atom bin/1d y 0.0 0.5 units box bound y -28.5 28.5 discard yes
fix 10 free ave/chunk 201 250 50250 bins vx density/number density/mass v_mvx c_s[1] c_s[2] c_s[4] norm all ave one file prof.chunk
fix 11 all ave/time 201 250 50250 c_fbot[1] c_fbot[2] c_ftop[1] c_ftop[2] ave one file walls.dat
run 1206000

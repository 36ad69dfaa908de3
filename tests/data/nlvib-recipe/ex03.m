% NLvib example 03 (two-DOF chain with a unilateral spring), with the example's parameters,
% harmonics, sample count, frequency range and continuation step: the harmonic-balance
% curve only (the example's shooting and time integration are not re-run).
mi = [1 1]; ki = [0 1 1]; di = .03*ki; Fex1 = [0; .1];
nl = struct('type', 'unilateralSpring', 'stiffness', 1e2, 'gap', 1, 'force_direction', [1; 0]);
sys = ChainOfOscillators(mi, di, ki, nl, Fex1);
H = 21; N = 2^10; Om_e = .5; Om_s = .8;
Q1 = (-Om_s^2*sys.M + 1i*Om_s*sys.D + sys.K) \ Fex1;
y0 = zeros((2*H+1)*length(Q1), 1);
y0(length(Q1) + (1:2*length(Q1))) = [real(Q1); -imag(Q1)];
Sopt = struct('Dscale', [ones(size(y0)); Om_s]);
% Octave's optimset does not take @fsolve (NLvib's default): its own options, spelled out.
solopt = optimset('Display', 'off', 'Jacobian', 'on', 'MaxIter', 50);
t0 = tic;
X = solve_and_continue(y0, @(X) HB_residual(X, sys, H, N, 'frf'), Om_s, Om_e, .0085, Sopt, {}, solopt);
printf('ex03: %d points in %.2f s of NLvib continuation\n', size(X, 2), toc(t0));
resolve_and_write(X, sys, H, N, {'dof1', 'dof2'}, eye(2), [outdir '/frc.csv']);

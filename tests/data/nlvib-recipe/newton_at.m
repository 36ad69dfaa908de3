function [x, ok, R] = newton_at(x, om, sys, H, N)
% Newton with backtracking on the residual norm, on NLvib's HB_residual at the fixed
% frequency om; ok when the residual norm falls below 1e-12 within 40 iterations.
ok = false;
[R, dR] = HB_residual([x; om], sys, H, N, 'frf');
for it = 1:40
  if norm(R) < 1e-12
    ok = true;
    return;
  end
  dx = -dR(:, 1:end-1) \ R;
  t = 1;
  while t > 1e-4
    [Rt, dRt] = HB_residual([x + t*dx; om], sys, H, N, 'frf');
    if norm(Rt) < norm(R)
      break;
    end
    t = t/2;
  end
  if t <= 1e-4
    return;
  end
  x = x + t*dx; R = Rt; dR = dRt;
end
ok = norm(R) < 1e-12;
end

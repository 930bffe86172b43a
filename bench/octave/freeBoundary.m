function B = freeBoundary(TR)
  % The boundary edges of a disk mesh as one ordered loop (b x 2), each edge in its
  % face's orientation, as MATLAB's freeBoundary returns them.
  f = TR.f;
  e = [f(:, [1 2]); f(:, [2 3]); f(:, [3 1])];
  n = max(f(:));
  key = (e(:, 1) - 1) * n + e(:, 2);
  rkey = (e(:, 2) - 1) * n + e(:, 1);
  be = e(~ismember(key, rkey), :);
  nxt = zeros(n, 1);
  nxt(be(:, 1)) = be(:, 2);
  B = zeros(rows(be), 2);
  s = be(1, 1);
  for k = 1:rows(be)
    B(k, :) = [s, nxt(s)];
    s = nxt(s);
  end
end

# each alias adds the depth of what it names
# expect: at most 64 levels of nesting
# expect: aliases included
extends: ../../../scenarios/balancer/workcell.yaml
x-a: &a [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]
description: [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[*a]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]
